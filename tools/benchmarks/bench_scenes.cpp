// Every bundled scene end to end (issue 24): `voxcam --backend B run SCENE --no-render`, one
// process per run (its wall time is what a user waits), on the CPU and, where a device is present,
// on CUDA. Prints the per-scene, per-stage table (metrics.json timing_s and its plan_steps) on
// stderr; the case's row gives the slowest scene. The G-code's hash per run shows whether the
// backends planned the same program.
//   VOXCAM_BENCH_SCENES=compound,pocket   only these scenes (default: every scenes/*.json)
//   VOXCAM_BENCH_REPEATS=3                runs per scene and backend, the median kept (default 1)
//   VOXCAM_SCENES_DIR, VOXCAM_EXE          where the scenes and the CLI are (default: as built)
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "core/parallel.h"
#include "tools/benchmarks/bench.h"

namespace voxcam::bench {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string envOr(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::string(v) : fallback;
}

// FNV-1a 64 of a file's bytes, 12 hex digits ("-" when missing).
std::string fileHash(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  if (!f) return "-";
  uint64_t h = 1469598103934665603ull;
  char buf[65536];
  while (f.read(buf, sizeof buf) || f.gcount() > 0) {
    for (std::streamsize i = 0; i < f.gcount(); ++i) {
      h ^= uint8_t(buf[i]);
      h *= 1099511628211ull;
    }
  }
  char out[32];
  std::snprintf(out, sizeof out, "%012llx", (unsigned long long)(h >> 16));
  return out;
}

struct SceneRun {
  double wall = 0;
  json timing;
  std::string hash;
  int code = -1;
};

// The plan's steps in the order they run, then the other stages.
const char* const kPlanSteps[] = {"part",     "voxelize",  "raycast", "roughing", "finish_raster",
                                  "contours", "mesh_drop", "linking", "post"};

}  // namespace

VOXCAM_BENCH("scenes/end to end") {
  BenchResult r;
  const std::string exe = envOr("VOXCAM_EXE", VOXCAM_EXE);
  const fs::path dir = envOr("VOXCAM_SCENES_DIR", VOXCAM_SCENES_DIR);
  if (!fs::exists(exe) || !fs::is_directory(dir)) {
    r.skipped = true;
    r.note = "voxcam or the scenes folder not found (VOXCAM_EXE, VOXCAM_SCENES_DIR)";
    return r;
  }
  std::vector<std::string> names;
  const std::string only = envOr("VOXCAM_BENCH_SCENES", "");
  if (!only.empty()) {
    std::stringstream ss(only);
    for (std::string n; std::getline(ss, n, ',');)
      if (!n.empty()) names.push_back(n);
  } else {
    for (const auto& e : fs::directory_iterator(dir))
      if (e.path().extension() == ".json") names.push_back(e.path().stem().string());
    std::sort(names.begin(), names.end());
  }
  const int repeats = std::max(1, std::atoi(envOr("VOXCAM_BENCH_REPEATS", "1").c_str()));
  std::vector<std::string> backends = {"cpu"};
  if (cudaAvailable()) backends.push_back("cuda");
  const fs::path out =
      fs::temp_directory_path() / ("voxcam_bench_scenes_" + std::to_string(getpid()));

  std::fprintf(stderr, "| scene | backend | total s | plan | load | simulate | measure |");
  for (const char* s : kPlanSteps) std::fprintf(stderr, " %s |", s);
  std::fprintf(stderr, " G-code |\n| --- | --- |");
  for (size_t k = 0; k < 5 + std::size(kPlanSteps); ++k) std::fprintf(stderr, " ---: |");
  std::fprintf(stderr, " --- |\n");
  double slowest = 0, sumCpu = 0;
  std::string slowestName;
  for (const std::string& name : names) {
    for (const std::string& b : backends) {
      std::vector<SceneRun> runs;
      for (int rep = 0; rep < repeats; ++rep) {
        SceneRun s;
        const fs::path o = out / (name + "_" + b);
        fs::remove_all(o);
        const std::string cmd = exe + " --quiet --backend " + b + " run " +
                                (dir / (name + ".json")).string() + " --no-render --out " +
                                o.string() + " >/dev/null 2>&1";
        const auto t0 = std::chrono::steady_clock::now();
        const int st = std::system(cmd.c_str());
        s.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        s.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
        std::ifstream f(o / "metrics.json");
        if (f) {
          const json m = json::parse(f, nullptr, false);  // discarded (not an object) when bad
          if (m.is_object()) s.timing = m.value("timing_s", json::object());
        }
        s.hash = fileHash(o / (name + ".ngc"));
        runs.push_back(std::move(s));
      }
      std::sort(runs.begin(), runs.end(),
                [](const SceneRun& a, const SceneRun& c) { return a.wall < c.wall; });
      const SceneRun& s = runs[runs.size() / 2];
      const auto num = [](const json& j, const char* k) {
        return j.contains(k) && j[k].is_number() ? j[k].get<double>() : 0.0;
      };
      std::fprintf(stderr, "| %s | %s | %.2f%s |", name.c_str(), b.c_str(), s.wall,
                   s.code == 0   ? ""
                   : s.code == 1 ? " (fail)"
                                 : " (error)");
      for (const char* k : {"plan", "load", "simulate", "measure"})
        std::fprintf(stderr, " %.2f |", num(s.timing, k));
      const json steps = s.timing.value("plan_steps", json::object());
      for (const char* k : kPlanSteps) std::fprintf(stderr, " %.2f |", num(steps, k));
      std::fprintf(stderr, " %s |\n", s.hash.c_str());
      if (b == "cpu") sumCpu += s.wall;
      if (s.wall > slowest) slowest = s.wall, slowestName = name + " " + b;
    }
  }
  fs::remove_all(out);
  r.seconds = sumCpu;
  r.metrics = {{"scenes", double(names.size())}, {"slowest s", slowest}};
  r.note = "seconds: all scenes on the CPU; slowest " + slowestName + "; table on stderr; " +
           std::to_string(cpuThreads()) + " threads" +
           (cudaAvailable() ? ", " + cudaDeviceName() : std::string());
  return r;
}

}  // namespace voxcam::bench
