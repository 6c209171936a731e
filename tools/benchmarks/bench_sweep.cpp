// Sweeps (issue 22): what the sweep machinery adds per variant on the local engine (worker
// start, sweep.json, the result folder's rename, task.json, collect), and `collect` of 1,000
// result folders. Targets: ≤ 0.2 s per variant beyond its own work, ≤ 5 s for the 1,000.
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "tools/benchmarks/bench.h"
#include "tools/sweep/collect.h"
#include "tools/sweep/sweep_dir.h"
#include "tools/sweep/sweep_spec.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace voxcam::bench {

namespace {

fs::path scratch(const std::string& name) {
  const fs::path p =
      fs::temp_directory_path() / ("voxcam_bench_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

void write(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary);
  f << text;
}

std::string pocketScene() {
  return (fs::path(VOXCAM_SOURCE_DIR) / "scenes" / "pocket.json").string();
}

// A metrics.json as verify writes it: every block, ten worst gouges, the checks.
json sampleMetrics(int k) {
  json worst = json::array();
  for (int i = 0; i < 10; ++i)
    worst.push_back({{"depth_mm", 0.001 * i}, {"at", {1.0 * i, 2.0, 3.0}}, {"lines", {100 + i}}});
  return {{"voxel_mm", 0.25},
          {"backend", "cpu"},
          {"moves", 12000 + k},
          {"removed_volume_mm3", 18000.5 + k},
          {"cycle_time_s", 300.0 + (k * 7919 % 1000) * 0.1},
          {"gouge",
           {{"max_depth_mm", 0.001 * (k % 30)},
            {"volume_mm3", 0.01},
            {"count", k % 5},
            {"worst", worst}}},
          {"residual", {{"max_mm", 0.3}, {"mean_mm", 0.05}, {"p95_mm", 0.2}, {"volume_mm3", 80.0}}},
          {"scallop", {{"max_mm", 0.001 * (k % 70)}, {"mean_mm", 0.004}, {"p95_mm", 0.01}}},
          {"uncut", {{"area_mm2", 0.0}, {"max_mm", 0.0}}},
          {"timing_s", {{"load", 0.1}, {"simulate", 1.2}, {"measure", 0.4}, {"plan", 2.0}}},
          {"verdict", k % 70 < 50 ? "pass" : "fail"},
          {"checks", {{{"name", "max_gouge"}, {"limit", 0.02}, {"value", 0.001}, {"pass", true}}}}};
}

}  // namespace

VOXCAM_BENCH("sweep/collect 1000 result folders") {
  const fs::path dir = scratch("collect");
  write(
      dir / "s.json", "{\"scene\": " + json(pocketScene()).dump() +
                          ", \"vary\": {\"operations[1].angle\": " +
                          [] {
                            json a = json::array();
                            for (int i = 0; i < 1000; ++i) a.push_back(i * 0.09);
                            return a.dump();
                          }() +
                          "}}");
  const sweep::Sweep s = sweep::loadSweep((dir / "s.json").string());
  const sweep::SweepDir d = sweep::createSweepDir(s, (dir / "out").string());
  const std::string program = [] {
    std::string p;
    for (int i = 0; i < 2000; ++i) p += "G1 X" + std::to_string(i * 0.01) + " Y1.5 Z-0.25 F1200\n";
    return p;
  }();
  for (int k = 0; k < 1000; ++k) {
    const fs::path v = d.variant(size_t(k));
    fs::create_directories(v);
    write(v / "metrics.json", sampleMetrics(k).dump(1));
    write(v / "task.json", json({{"variant", k},
                                 {"engine", "local"},
                                 {"host", "bench"},
                                 {"work_s", 3.2},
                                 {"program", "pocket.ngc"},
                                 {"report", ""}})
                               .dump(1));
    write(v / "pocket.ngc", program);
  }
  BenchResult r;
  size_t rows = 0;
  r.seconds = timeMedian([&] { rows = sweep::collectSweep(d.root).rows.size(); }, 3);
  r.metrics = {{"folders", double(rows)}, {"folders/s", rows / r.seconds}};
  r.note = "target <= 5 s";
  fs::remove_all(dir);
  return r;
}

VOXCAM_BENCH("sweep/local overhead per variant") {
  BenchResult r;
  if (!fs::exists(VOXCAM_EXE)) {
    r.skipped = true;
    r.note = "voxcam not built";
    return r;
  }
  const fs::path dir = scratch("overhead");
  constexpr int kVariants = 8;
  write(dir / "s.json",
        "{\"scene\": " + json(pocketScene()).dump() +
            ", \"vary\": {\"operations[1].angle\": [0, 15, 30, 45, 60, 75, 90, 105]},"
            " \"set\": {\"simulation.voxel\": 1.0}, \"render\": false}");
  // One worker: the variants run one after the other, so wall time = their work + the overhead.
  const std::string out = (dir / "out").string();
  const std::string cmd = std::string(VOXCAM_EXE) + " --quiet sweep " + (dir / "s.json").string() +
                          " --out " + out + " --jobs 1 >/dev/null 2>&1";
  const auto t0 = std::chrono::steady_clock::now();
  const int st = std::system(cmd.c_str());
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!WIFEXITED(st) || WEXITSTATUS(st) != 0) {
    r.skipped = true;
    r.note = "the sweep failed (exit " + std::to_string(WEXITSTATUS(st)) + ")";
    return r;
  }
  double work = 0;
  for (int k = 0; k < kVariants; ++k) {
    std::ifstream f(fs::path(out) / "variants" / std::to_string(k) / "task.json");
    work += json::parse(f)["work_s"].get<double>();
  }
  r.seconds = wall;
  r.metrics = {{"overhead s/variant", (wall - work) / kVariants},
               {"work s/variant", work / kVariants}};
  r.note = std::to_string(kVariants) + " pocket variants at 1 mm, --jobs 1; target <= 0.2 s";
  fs::remove_all(dir);
  return r;
}

}  // namespace voxcam::bench
