#pragma once
// Steep-and-shallow finishing: a raster on the shallow cells plus constant-z contours (waterlines)
// on the steep ones, both through the gouge-free update.
//
// Why: a raster's CL points sit on a regular XY lattice, so on a flank of slope α their spacing ON
// THE SURFACE grows as 1/cos α — across the rows (the stepover) and along them (the point step).
// At 80° a 0.3 mm stepover is 1.7 mm on the surface and a 3 mm ball leaves 0.27 mm scallops
// (the compound scene's sphere and cylinder flanks). A contour at height z is horizontal, so its
// points are as dense on the surface as in plan view, and neighbouring contours dz apart are
// dz / sin α ≤ dz / sin(steepAngle) apart on the surface: choosing dz = interval·sin(steepAngle)
// keeps every steep flank within the raster's own stepover, whatever its azimuth.
//
// Steep is decided on the CL height field F (the gouge-free tip height, on the raster's lattice):
// for a ball its slope at a CL point is the part's slope at the contact point. The contours are
// the iso-lines of F on a finer lattice (marching squares, oriented so that climb milling keeps the
// higher side on the right), each point dropped again (gouge_free.h): the contour only chooses
// where the CL points go, the drop decides their heights, so the guarantee is the raster's. With
// the part's mesh (for a cutter MeshDrop supports) the contours follow the exact drop on the
// triangles instead: the height map is conservative on a steep flank by up to a ray spacing times
// the slope (a wall-guarded cell takes its higher neighbour), which left 0.1-0.25 mm of stock on a
// 70° flank whatever the contour spacing; on the mesh the contour touches the flank.
// Steps of F steeper than kCliffSlope between two fine lattice points (the tool dropping off a
// wall's top edge) are a cliff, not a flank: contours would stack there, so those cells are left to
// the raster's staircase.
#include <cstddef>
#include <string>
#include <vector>

#include "core/cutter.h"
#include "core/height_map.h"
#include "core/parallel.h"
#include "planner/gouge_free.h"
#include "planner/mesh_drop.h"
#include "planner/path_template.h"
#include "planner/roughing.h"

namespace voxcam::planner {

enum class FinishStrategy { Raster, SteepAndShallow };
// "raster" | "steep_and_shallow"; throws UsageError naming `where`.
FinishStrategy parseFinishStrategy(const std::string& s, const std::string& where = "--strategy");

struct SteepShallowOptions {
  FinishingOptions raster;      // the shallow raster: interval, angle, milling, point step
  double steepAngleDeg = 45;    // CL surface steeper than this (degrees from horizontal) is steep
  double contourStep = 0;       // mm between contour levels; 0: interval·sin(steepAngle)
  double contourLattice = 0;    // mm, lattice of the contour CL points; 0: ≤ interval / 8
};

// Wall seconds of contourPasses' steps (metrics.json timing_s.plan_steps, benchmarks).
struct ContourTimes {
  double fieldS = 0;     // the CL field F (its exact drops included)
  double segmentsS = 0;  // marching squares
  double chainsS = 0;    // segments walked into chains, thinned
  double placeS = 0;     // the kept points bisected onto the mesh
  double orderS = 0;     // nearest-neighbour order
  double meshS = 0;      // of those, inside MeshDrop::dropMany
  int dropCalls = 0;     // dropMany batches
};

struct SteepShallowStats {
  size_t steepCells = 0, shallowCells = 0;  // raster-lattice cells of the region
  size_t contourLevels = 0, contourPasses = 0, contourPoints = 0;
  double contourStep = 0, contourLattice = 0;  // mm, as used
  double rasterS = 0;    // wall seconds of the shallow raster (its exact drops included)
  double contourS = 0;   // wall seconds of the contours, their setup included
  ContourTimes contour;  // contourS in steps
};

// Finishing passes over `region`: the raster of `part` (the finishing DropMap) on its shallow
// cells, then the contours top-down over the steep cells (grown by one cell for overlap).
// `partSafe` is the wall-guarded height map `part` was built on, `cutter` its tool: the contours
// drop on a finer lattice of the same map. floorZ: the tool never goes below it. Throws
// InputError for a steep angle outside (0, 90), a non-positive contour step or lattice, or a
// depth-of-cut limit (raster.maxDepth, not supported by the contours); ResourceError beyond the
// memory budget.
std::vector<std::vector<Vec3d>> steepAndShallowPasses(const HeightMap& partSafe,
                                                      const Cutter& cutter, const DropMap& part,
                                                      const DropMap* stock, const Region& region,
                                                      double floorZ,
                                                      const SteepShallowOptions& opts,
                                                      Backend backend = Backend::Cpu,
                                                      SteepShallowStats* stats = nullptr,
                                                      const MeshDrop* mesh = nullptr);

// The contour part alone (also for tests). `fine` is a DropMap of the finishing map with a fine
// lattice; the CL field is sampled every `stride` lattice steps over the lattice points whose
// nearest map cell is set in `mask` (nx·ny of fine.layout()) and the cutter touches the part.
// Levels floorZ + k·dz, top-down; each contour point is the last fine lattice point on the low
// side of its crossing (its drop below the level, found by bisection), at z = level: clear of
// the map there by guarantee (1) of gouge_free.h and at most one fine step from touching.
// Oriented for `milling` (climb: higher side on the right; zigzag: closed loops so, open ones
// from their nearer end), points ≤ pointStep apart. With `mesh`, the field and the crossings are
// the mesh's exact drop (each point bisected to 1/4096 of a lattice step on its low side), in
// batches through MeshDrop::dropMany on `backend` (the same result on every backend).
std::vector<std::vector<Vec3d>> contourPasses(
    const DropMap& fine, int stride, const std::vector<uint8_t>& mask, double floorZ, double dz,
    double pointStep, Milling milling, size_t* levels = nullptr, const MeshDrop* mesh = nullptr,
    Backend backend = Backend::Cpu, ContourTimes* times = nullptr);

}  // namespace voxcam::planner
