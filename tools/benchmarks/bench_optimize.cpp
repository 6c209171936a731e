// `voxcam optimize` (issue 25) on the freeform_mold scene's program (6.35 mm ball roughing +
// 3.175 mm ball finishing at a 10 µm scallop, both 2 flutes, S18000): the scene is planned with
// `voxcam run` (not timed), then optimised for a 0.03 mm chip load; the case reports the optimize
// wall time and the cycle time before and after, in total and for the finishing tool (T2).
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "tools/benchmarks/bench.h"

namespace voxcam::bench {
namespace {

namespace fs = std::filesystem;

VOXCAM_BENCH("optimize/freeform_mold chip load 0.03") {
  BenchResult r;
  if (!fs::exists(VOXCAM_EXE)) {
    r.skipped = true;
    r.note = "voxcam not built";
    return r;
  }
  const fs::path dir = fs::temp_directory_path() / ("voxcam_bench_opt_" + std::to_string(getpid()));
  fs::remove_all(dir);
  const std::string exe = VOXCAM_EXE;
  const std::string scene =
      (fs::path(VOXCAM_SOURCE_DIR) / "scenes" / "freeform_mold.json").string();
  const std::string plan = exe + " --quiet run " + scene + " --out " + (dir / "run").string() +
                           " --no-render >/dev/null 2>&1";
  int st = std::system(plan.c_str());
  if (!WIFEXITED(st) || (WEXITSTATUS(st) != 0 && WEXITSTATUS(st) != 1)) {
    r.skipped = true;
    r.note = "voxcam run failed";
    return r;
  }
  const std::string opt = exe + " --quiet optimize --gcode " +
                          (dir / "run" / "freeform_mold.ngc").string() +
                          " --blank box:0,0,0,80,60,25 --voxel 0.25"
                          " --tool 'T1={\"type\":\"ball\",\"D\":6.35,\"flute\":25,\"flutes\":2}'"
                          " --tool 'T2={\"type\":\"ball\",\"D\":3.175,\"flute\":20,\"flutes\":2}'"
                          " --chip-load 0.03 --max-feed 5000 --out " +
                          (dir / "opt").string() + " >/dev/null 2>&1";
  const auto t0 = std::chrono::steady_clock::now();
  st = std::system(opt.c_str());
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!WIFEXITED(st) || WEXITSTATUS(st) > 1) {
    r.skipped = true;
    r.note = "voxcam optimize failed";
    return r;
  }
  std::ifstream f(dir / "opt" / "metrics.json");
  const auto m = nlohmann::json::parse(f);
  const auto& fo = m["feed_optimization"];
  r.metrics = {{"cycle before s", fo["cycle_time_s"]["before"].get<double>()},
               {"cycle after s", fo["cycle_time_s"]["after"].get<double>()},
               {"saving %", fo["cycle_time_s"]["saving_pct"].get<double>()},
               {"moves", m["moves"].get<double>()},
               {"moves split", fo["moves_split"].get<double>()}};
  if (fo["per_tool_s"].contains("T2"))
    r.metrics.push_back({"T2 before s", fo["per_tool_s"]["T2"].value("before", 0.0)});
  if (fo["per_tool_s"].contains("T2"))
    r.metrics.push_back({"T2 after s", fo["per_tool_s"]["T2"].value("after", 0.0)});
  r.note = std::string("proof ") + (m.value("verdict", "fail") == "pass" ? "pass" : "FAIL");
  fs::remove_all(dir);
  return r;
}

}  // namespace
}  // namespace voxcam::bench
