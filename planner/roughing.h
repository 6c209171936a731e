#pragma once
// Roughing and finishing passes on height maps.
//
// Roughing is z-level: levels stepdown apart from the stock top down to the part floor; at each
// level a raster (rough stepover) over the stock, every point at max(level, gouge-free height of
// the cutter grown by the allowance), kept where the cutter removes stock. The stock model is a
// blank HeightMap lowered by each kept CL point's cutter (DropMap::stamp), level by level: for
// 3-axis work the stock is a height field seen from the tool axis, so the top surface is all the
// finishing tool needs (it does not model undercuts, which a 3-axis tool cannot reach anyway).
//
// Finishing is the gouge-free update of a raster over the part silhouette grown by the tool
// radius, optionally no deeper than maxDepth below the (roughed) stock.
#include <vector>

#include "core/parallel.h"
#include "planner/gouge_free.h"
#include "planner/path_template.h"

namespace voxcam::planner {

struct RoughingOptions {
  double stepdown = 1;       // mm between levels
  double stepover = 1;       // mm between rows
  double angleDeg = 0;
  Milling milling = Milling::Zigzag;
  double pointStep = 0;      // mm; 0: half the map spacing
  double minCut = 0.01;      // mm the cutter must reach below the stock for a point to be kept
};

// Passes level by level. `partGrown` uses the rough cutter grown by the allowance; `stock` uses the
// rough cutter itself and is lowered by every kept point. floorZ: the lowest level (part bottom).
// `entryTops` (optional) receives, per pass, the stock's touching height at the pass's first point
// as it stood before the pass's level was cut — where the entry's rapid must stop (linkPasses).
// Throws InputError for stepdown or stepover ≤ 0.
std::vector<std::vector<Vec3d>> roughingPasses(const DropMap& partGrown, DropMap& stock,
                                               double floorZ, const RoughingOptions& opts,
                                               Backend backend = Backend::Cpu,
                                               std::vector<double>* entryTops = nullptr);

struct FinishingOptions {
  double interval = 1;       // mm between rows
  double angleDeg = 0;
  Milling milling = Milling::Zigzag;
  double pointStep = 0;      // mm; 0: half the map spacing
  double maxDepth = kInf;    // mm below the stock the cutter may go (needs stock)
};

// Gouge-free finishing passes over `region`. floorZ: the tool never goes below it.
std::vector<std::vector<Vec3d>> finishingPasses(const DropMap& part, const DropMap* stock,
                                                const Region& region, double floorZ,
                                                const FinishingOptions& opts,
                                                Backend backend = Backend::Cpu);

}  // namespace voxcam::planner
