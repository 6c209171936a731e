#pragma once
// Roughing before finishing (paper step 7): z-level on the flat, radial levels on the cylinder.
// From the rough tool's dense CL passes (gouge-free tip heights h), level k at top − k·stepdown
// (down to the lowest CL point) cuts at max(level, h + allowance) wherever h + allowance lies
// below the previous level (there the previous level left material). The allowance is measured
// along the tool axis (vertical / radial): the rough tool stays at least that far above its own
// gouge-free position, so it never touches the part and leaves ≥ allowance·cos(slope) normal to it.
#include <vector>

#include "core/math.h"

namespace voxcam::relief {

struct RoughingSpec {
  double top = 0;        // stock top (0 flat, R cylinder)
  double stepdown = 1;   // mm, > 0
  double allowance = 0;  // mm, ≥ 0
  double minCut = 0.01;  // mm a point must cut below the previous level to be kept
};

// Runs of cutting points per level, level by level, alternate passes reversed (zigzag). `axis`:
// the coordinate that varies along each pass (0 x, 1 v). Throws UsageError for bad stepdown or
// allowance.
std::vector<std::vector<Vec3d>> roughingLevels(const std::vector<std::vector<Vec3d>>& cl, int axis,
                                               const RoughingSpec& spec);

}  // namespace voxcam::relief
