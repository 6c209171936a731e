#pragma once
// Relief passes → one operation's Toolpath points. Each pass: rapid to the clearance height above
// its first point, plunge, feed along it, rapid back up. On the cylinder the pass coordinates
// (x, s, Z) become (X, Y = 0, Z, A = s/R in degrees): A is continuous (never wrapped to 0..360),
// so no move unwinds mid-pass, and rapids between passes turn A at the clearance radius.
#include <vector>

#include "gcode/toolpath.h"

namespace voxcam::relief {

struct LinkSpec {
  bool cylinder = false;
  double radius = 0;     // cylinder radius R (mm)
  double top = 0;        // stock top: 0 flat, R cylinder
  double clearance = 1;  // mm above the top for rapids between passes
};

// Machine coordinates of a pass point.
Vec4d reliefMachinePoint(const Vec3d& p, const LinkSpec& s);
// Passes in machining order; zigzag: reverses every other pass first.
std::vector<gcode::ToolpathPoint> linkReliefPasses(const std::vector<std::vector<Vec3d>>& passes,
                                                   const LinkSpec& s);
// Reverses every other pass in place (zigzag order).
void zigzag(std::vector<std::vector<Vec3d>>& passes);

}  // namespace voxcam::relief
