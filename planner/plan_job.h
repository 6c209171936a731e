#pragma once
// `voxcam plan` as one function: part mesh → voxel model → height maps of part and stock →
// optional z-level roughing (stock lowered by it) → gouge-free finishing raster → linked Toolpath
// → G-code through gcode/post.h.
#include <string>
#include <utility>
#include <vector>

#include "core/mesh.h"
#include "core/parallel.h"
#include "core/step_laps.h"
#include "core/voxelize.h"
#include "gcode/post.h"
#include "gcode/toolpath.h"
#include "planner/path_template.h"
#include "planner/steep_shallow.h"

namespace voxcam::planner {

struct PlanOptions {
  std::string partPath;          // mesh file (STL/OBJ/PLY/3MF)
  double voxel = 0.5;            // mm
  VoxelizeMethod voxelizeMethod = VoxelizeMethod::NarrowBand;
  double raySpacing = 0;         // mm between rays; 0: the voxel
  int sub = 4;                   // CL lattice points per ray cell per axis
  bool meshHeights = true;       // part heights also from the mesh (refineHeightsOnMesh)
  // Finishing CL points near sharp features re-dropped on the mesh itself (mesh_drop.h; ball and
  // flat end mills): the height map misses a ridge between its rays by up to its rise above them.
  bool meshDrop = true;
  double sharpTol = 0.005;       // mm: kink (second difference beyond the smooth bend) that marks a ridge

  std::string finishTool;        // TOOL string, required
  double stepover = 0;           // mm; or
  double scallop = 0;            // mm target scallop height (used when stepover is 0)
  double angleDeg = 0;
  Milling milling = Milling::Zigzag;
  double finishMaxDepth = kInf;  // mm below the stock per finishing pass
  // Finishing strategy (steep_shallow.h): the raster alone, or the raster on the shallow cells
  // plus constant-z contours on the steep ones (a raster's stepover grows as 1/cos(slope)).
  FinishStrategy strategy = FinishStrategy::Raster;
  double steepAngleDeg = 45;     // steep_and_shallow: cells steeper than this get contours
  double contourStep = 0;        // mm between contour levels; 0: stepover·sin(steep angle)

  std::string roughTool;         // empty: no roughing
  double stepdown = 0, roughStepover = 0, allowance = 0.5;

  std::string blank;             // BLANK string; empty: the part's box (top +1 mm)
  double safeZ = kNaN;           // mm; NaN: 5 mm above the stock top
  double feed = 1000, plungeFeed = 300, spindle = 10000;  // finishing feed; rough uses the same
  double roughFeed = kNaN;       // NaN: feed
  double rampAngleDeg = 0;       // 0: plunge entries
  double chordTol = 0.001;       // mm
  gcode::PostDialect post = gcode::PostDialect::LinuxCNC;
  Backend backend = Backend::Cpu;
  std::string outPath;           // G-code file; empty: not written
  bool progress = false;         // one line per step on stderr (its wall seconds), unless quiet

  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
};

struct PlanStats {
  double voxelizeS = 0, raycastS = 0, roughS = 0, finishS = 0, linkS = 0, postS = 0, totalS = 0;
  double meshDropS = 0;          // part of finishS: sharp cells + exact drops on the mesh
  double meshInDropS = 0;        // part of meshDropS: inside MeshDrop::dropMany (CPU or device)
  double meshBuildS = 0;         // part of finishS, not of meshDropS: the exact drop's tables
                                 // when the contours build them (else meshDropS holds them)
  double rasterS = 0;            // part of finishS: the finishing raster (its exact drops included)
  double contourS = 0;           // part of finishS: steep_and_shallow's contours (their drops too)
  double contourDropS = 0;       // part of contourS: inside MeshDrop::dropMany
  size_t triangles = 0, roughPoints = 0, finishPoints = 0;
  size_t meshChecked = 0, meshLifted = 0;  // finishing CL points re-dropped / raised on the mesh
  size_t meshInserted = 0;       // points added where a chord sagged into the mesh
  double meshMaxLift = 0;        // mm
  double finishInterval = 0;
  size_t steepCells = 0, contourPasses = 0, contourPoints = 0;  // steep_and_shallow
  Backend backend = Backend::Cpu;
  // Every step's wall seconds in the order run (benchmarks): the totals above, finer.
  StepTimes steps;
};

struct PlanResult {
  gcode::Toolpath toolpath;
  PlanStats stats;
};

// Plans from a mesh already in memory (partPath is ignored). Throws InputError for bad options or
// an open mesh, ResourceError beyond the memory budget.
PlanResult planMesh(const Mesh& part, const PlanOptions& opts);
// Loads opts.partPath, plans, and writes opts.outPath (temporary name + rename) when given.
PlanResult planJob(const PlanOptions& opts);

// Parses "linuxcnc" | "grbl" | "fanuc"; throws UsageError.
gcode::PostDialect parsePostDialect(const std::string& s);

}  // namespace voxcam::planner
