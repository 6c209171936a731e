#pragma once
// The `voxcam simulate` job as a library call (the CLI only maps options onto this struct):
// interpret the program, build the stock from BLANK, cut, and write into outDir
//   metrics.json (INTERFACES.md: voxel_mm, backend, moves, removed_volume_mm3, cycle_time_s,
//   timing_s{load, simulate}, plus "findings"), stock.vxs (stock_io.h) and stock.stl,
// each under a temporary name renamed on success.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/parallel.h"
#include "simulator/job_common.h"

namespace voxcam::simulator {

struct SimulateJobOptions {
  std::string gcodePath;
  std::string blank;               // BLANK string
  std::string outDir;
  // "ball:6" (every tool number) or "T1=ball:6"; empty: the program's header comments.
  std::vector<std::string> tools;
  double voxel = 0;                // mm
  std::string unitsIn = "mm";      // mm | inch: units at program start
  ProgramSetup program;            // subroutine folders, machine profile (job_common.h)
  Backend backend = Backend::Auto;
  bool writeStl = true;
  bool writePly = false;
  bool progress = true;
  CollisionSetup collide;  // fixtures, tool library, clearance, dogleg (job_common.h)
  // Engagement (issue 25, engagement.h): with `engagement` metrics get an "engagement" block of
  // per-tool summaries; a non-empty engagementPath also gets one JSON line per move. CPU removal.
  bool engagement = false;
  std::string engagementPath;
  int flutes = 0;         // override of the tools' flute counts (0: the tools')
  double spindleRpm = 0;  // override of the program's S (0: the program's)
  std::string material;   // preset name or MAT.json (power estimate); "" none
};

// Runs the job and returns the metrics written to outDir/metrics.json. Throws InputError (bad
// program, blank or tool), UsageError (bad options), ResourceError (memory budget).
nlohmann::json runSimulateJob(const SimulateJobOptions& opts);

}  // namespace voxcam::simulator
