// Relief benchmark (issue 7): a 2000 × 2000-pixel image at 0.05 mm/pixel (100 × 100 mm, 3 mm deep),
// 3 mm ball finishing at 0.3 mm stepover — the pipeline after image decoding (smoothing, heights,
// B-spline fit, fine grid, inverse-offset CL points, chord rule, linking; no imgcodecs here, so
// the binary still travels to the device machine). The image is generated in memory with the
// formula of tools/benchmarks/relief_bench_image.py, which writes the same image as a PNG for
// `voxcam relief` and LinuxCNC's image-to-gcode. VOXCAM_BENCH_RELIEF_PX (side) and
// VOXCAM_BENCH_RELIEF_STEPOVER scale it.
#include <malloc.h>

#include <cmath>
#include <cstdlib>

#include "core/parallel.h"
#include "planner/relief/relief_pipeline.h"
#include "tools/benchmarks/bench.h"

using namespace voxcam;

namespace {

double envOr(const char* name, double fallback) {
  const char* v = std::getenv(name);
  return v ? std::atof(v) : fallback;
}

}  // namespace

namespace voxcam::bench {

// Gray in [0, 1] at (x, y) mm, y down the image from its top row (relief_bench_image.py).
double reliefBenchGray(double x, double y) {
  double g = 0.55 + 0.3 * std::sin(2 * kPi * x / 23) * std::cos(2 * kPi * y / 17) +
             0.15 * std::sin(2 * kPi * (x + y) / 9);
  if (std::hypot(x - 30, y - 30) < 12) g = 0.1;
  if (std::hypot(x - 70, y - 60) < 8) g = 1.0;
  return std::clamp(g, 0.0, 1.0);
}

}  // namespace voxcam::bench

VOXCAM_BENCH("relief flat 2000x2000 ball:3 finish") {
  const int n = int(envOr("VOXCAM_BENCH_RELIEF_PX", 2000));
  const double px = 100.0 / n;
  cv::Mat gray(n, n, CV_32FC1);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c)
      // 8-bit levels, as the PNG the peers read holds.
      gray.at<float>(r, c) =
          float(std::round(255 * bench::reliefBenchGray((c + 0.5) * px, (r + 0.5) * px)) / 255);
  relief::ReliefJobOptions o;
  o.width = 100;
  o.depth = 3;
  o.tool = "ball:3";
  o.stepover = envOr("VOXCAM_BENCH_RELIEF_STEPOVER", 0.3);
  o.progress = false;
  relief::ReliefPlan plan;
  // Keep freed big buffers in the heap for reuse: fresh pages cost a fault each, which dominates
  // the relief pipeline's allocation-heavy steps on a VM (measured: ~18 % of its time).
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  relief::reserveHugePageHeap(size_t(512) << 20);
  bench::BenchResult r;
  r.seconds = bench::timeMedian([&] { plan = relief::planRelief(gray, o); }, 3);
  const relief::ReliefStats& s = plan.stats;
  r.metrics = {{"CL points/s", double(s.finishDense) / r.seconds},
               {"dense CL points", double(s.finishDense)},
               {"kept points", double(s.finishPoints)},
               {"smooth s", s.smoothS},
               {"heights s", s.heightsS},
               {"spline s", s.splineS},
               {"grid s", s.fieldS},
               {"CL s", s.finishS},
               {"chord+link s", s.chordS}};
  r.note = std::to_string(n) + " px, stepover " + std::to_string(o.stepover) + " mm, CPU " +
           std::to_string(cpuThreads()) + " threads";
  return r;
}
