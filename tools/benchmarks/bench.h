#pragma once
// A tiny benchmark registry: each bench_<topic>.cpp registers cases with VOXCAM_BENCH(name);
// tools/bench runs voxcam_bench, which times them and prints one table. A case reports its own
// metrics (rate, bytes, ratio) through BenchResult so figures read as ratios within one run.
#include <functional>
#include <string>
#include <vector>

namespace voxcam::bench {

struct Metric {
  std::string name;   // "samples/s", "bytes/mm2", "ratio vs rs274"
  double value = 0;
};

struct BenchResult {
  double seconds = 0;            // wall time of the measured region (median of repeats)
  std::vector<Metric> metrics;
  std::string note;              // e.g. the card name, or why the case was skipped
  bool skipped = false;
};

using BenchFn = std::function<BenchResult()>;

struct Registrar {
  Registrar(const char* name, BenchFn fn);
};

// Runs f() `repeats` times and returns the median wall seconds.
double timeMedian(const std::function<void()>& f, int repeats = 5);

}  // namespace voxcam::bench

#define VOXCAM_BENCH_CAT2(a, b) a##b
#define VOXCAM_BENCH_CAT(a, b) VOXCAM_BENCH_CAT2(a, b)
#define VOXCAM_BENCH(name)                                                            \
  static ::voxcam::bench::BenchResult VOXCAM_BENCH_CAT(benchFn_, __LINE__)();         \
  static ::voxcam::bench::Registrar VOXCAM_BENCH_CAT(benchReg_, __LINE__)(            \
      name, &VOXCAM_BENCH_CAT(benchFn_, __LINE__));                                   \
  static ::voxcam::bench::BenchResult VOXCAM_BENCH_CAT(benchFn_, __LINE__)()
