#pragma once
// `voxcam optimize` (issue 25): feeds from the simulated engagement. Simulates the program with
// engagement recording (engagement.h), gives every cutting move the feed that holds the target
// (a chip load, a removal rate, or a material's chip load under its power limit), splits straight
// level lines where the engagement changes, gives moves in air the air feed, then proves the
// result: the optimised program is simulated again and must leave the same stock voxels (byte
// for byte) along the same geometry (move by move). Writes outDir/optimized.ngc and
// outDir/metrics.json ("feed_optimization"); the CLI adds report.html.
//
// Only F words change and straight lines are split; rapids, arcs (one feed each), coordinates
// and every other word stay as written. Descending moves (plunges, ramps) keep at most their
// programmed feed. Lines that produce several moves keep their programmed feed.
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/parallel.h"
#include "gcode/move.h"
#include "simulator/engagement.h"
#include "simulator/job_common.h"

namespace voxcam::simulator {

struct FeedTargets {
  double chipLoadMm = 0;             // max chip thickness hex to hold (mm/tooth); 0 none
  double mrrMm3Min = 0;              // removal rate to hold; 0 none
  std::optional<Material> material;  // kc for power; its chip load when chipLoadMm is 0
  double minFeed = 0, maxFeed = 0, airFeed = 0;  // mm/min (resolved: > 0)
  double minSegmentMm = 1;                       // shortest piece a split leaves
  double tolerance = 0.1;  // relative feed change that is worth a new F / a split
  int flutes = 0;          // 0: the tool's
  double spindleRpm = 0;   // 0: the program's
  bool allowSplit = true;
};

struct OptimizeJobOptions {
  std::string gcodePath, blank, outDir, unitsIn = "mm";
  std::vector<std::string> tools;
  double voxel = 0;
  ProgramSetup program;
  Backend backend = Backend::Auto;
  bool progress = true;
  double chipLoadMm = 0, mrrMm3Min = 0;
  std::string material;
  double minFeed = 0, maxFeed = 0, airFeed = 0;  // 0: not given
  double minSegmentMm = 1, tolerance = 0.1;
  int flutes = 0;
  double spindleRpm = 0;
};

// The rewritten program and what changed.
struct OptimizedProgram {
  std::string text;
  bool changed = false;
  size_t linesChanged = 0, movesSplit = 0, piecesAdded = 0, airMoves = 0;
  double feedLo = 0, feedHi = 0;  // range of the feeds written (cutting moves)
  std::string splitDisabled;      // why no move was split ("" none)
  // Per move of the original: the feeds its pieces got (one entry when not split).
  std::vector<std::vector<double>> pieceFeeds;
};

// Rewrites `text` (the program that produced sim.moves(), engagement recorded) for `targets`.
// Throws UsageError for a program it cannot rewrite safely (inch, inverse time, subroutines).
OptimizedProgram optimizeProgram(const std::string& text, const Simulation& sim,
                                 const std::vector<MoveEngagement>& eng, const FeedTargets& targets,
                                 double machineMaxFeed);

// Voxels whose bytes differ between two stocks of the same grid (SIZE_MAX: different grids).
size_t differingVoxels(const Stock& a, const Stock& b);

// Checks that `after` traces the geometry of `before` move by move: every original move is one
// or more consecutive moves of the same kind (lines: collinear pieces; arcs: the same arc) with
// the same ends within tol mm. Returns the source line of the first original move that differs
// (0: identical).
int firstGeometryMismatch(const gcode::MoveList& before, const gcode::MoveList& after,
                          double tol = 1e-5);

// Runs the job and returns metrics.json. Throws InputError, UsageError (bad targets, feeds,
// flutes, spindle speed; before anything is written).
nlohmann::json runOptimizeJob(const OptimizeJobOptions& opts);

}  // namespace voxcam::simulator
