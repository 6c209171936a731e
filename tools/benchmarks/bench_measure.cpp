// Measurement (issue 6): 1M part-surface samples measured on the CPU (target ≤ 3 s on 2 cores)
// and on CUDA (target ≤ 20 ms on one H100).
//
// What the time (`seconds`, median of 3 Measurer::run calls) includes: the whole measurement
// call — sampling the part surface (1M samples), every sample's exact deviation (on CUDA: pinned
// staging, upload, both kernel tiers, the residual pre-filter on the part BVH, download, the
// host's CGAL corrections of the flagged and gouging samples), uncut classification, gouge
// regions with their refinement, the voxel-free confirmation, residual / scallop statistics
// with the peak refinement, the histogram. Excludes (reported apart): the simulation
// (simulate_s), the Measurer set-up (setup_s: primitives regenerated per move, culling chunks,
// the part's CGAL tree) and, on CUDA, the one-time upload of that data and of the part BVH
// (made by the first run, which is therefore not the median), and the pinned buffers' first
// allocation. Metrics *_ms break the median run down by phase (Measurement::phases).
// A 10×10×0.2 mm plate finished by a ball 4 at stepover 0.5 (scallop 0.0157 mm) at 0.05 mm
// voxels, plus a 20 µm plunge (one gouge region); the spacing is chosen so the plate's surface
// gets 1M samples (VOXCAM_BENCH_MEASURE_SAMPLES overrides). Timed: Measurer::run (sampling,
// every sample's exact deviation, uncut classification, gouge regions, refinement, statistics);
// the simulation and the Measurer set-up (primitives regenerated per move) are reported apart.
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <string>
#include <utility>
#include <vector>

#include "core/blank_spec.h"
#include "core/cutter.h"
#include "core/mesh.h"
#include "simulator/measure.h"
#include "simulator/simulation.h"
#include "simulator/stock.h"
#include "tools/benchmarks/bench.h"

namespace {

using namespace voxcam;
using namespace voxcam::simulator;

Mesh plate() {
  Mesh m;
  const Aabb b{Vec3d(0, 0, -0.2), Vec3d(10, 10, 0)};
  for (int k = 0; k < 8; ++k)
    m.vertices.emplace_back(k & 1 ? b.max.x() : b.min.x(), k & 2 ? b.max.y() : b.min.y(),
                            k & 4 ? b.max.z() : b.min.z());
  const int f[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                       {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : f) {
    m.triangles.emplace_back(q[0], q[1], q[2]);
    m.triangles.emplace_back(q[0], q[2], q[3]);
  }
  return m;
}

gcode::MoveList program() {
  gcode::MoveList moves;
  Vec4d p(-3, -0.5, 2, 0);
  int line = 1;
  auto add = [&](gcode::MoveKind k, const Vec4d& to) {
    gcode::Move m;
    m.kind = k;
    m.from = p;
    m.to = to;
    m.feed = 1000;
    m.tool = 1;
    m.line = ++line;
    m.fromUnknown = moves.empty();
    moves.push_back(m);
    p = to;
  };
  add(gcode::MoveKind::Rapid, Vec4d(-3, -0.5, 2, 0));
  for (int k = -1; k <= 21; ++k) {
    const double y = 0.5 * k;
    add(gcode::MoveKind::Rapid, Vec4d(-3, y, 2, 0));
    add(gcode::MoveKind::Feed, Vec4d(-3, y, 0, 0));
    add(gcode::MoveKind::Feed, Vec4d(13, y, 0, 0));
    add(gcode::MoveKind::Rapid, Vec4d(13, y, 2, 0));
  }
  add(gcode::MoveKind::Rapid, Vec4d(5.1, 4.9, 2, 0));
  add(gcode::MoveKind::Feed, Vec4d(5.1, 4.9, -0.02, 0));
  add(gcode::MoveKind::Feed, Vec4d(5.1, 4.9, 2, 0));
  return moves;
}

// The whole case on one backend. Timed: Measurer::run (median of 3); on CUDA the kernels alone
// (kernel_ms), the sample / result transfers (transfer_ms) and the per-sample pass with the host's
// mesh corrections (evaluate_ms) are reported as metrics of the same (median) run.
bench::BenchResult measureCase(Backend b) {
  using Clock = std::chrono::steady_clock;
  bench::BenchResult r;
  if (b == Backend::Cuda && !cudaAvailable()) {
    r.skipped = true;
    r.note = cudaBuilt() ? "no CUDA device" : "built without CUDA";
    return r;
  }
  const double voxel = 0.05;
  const std::string blankStr = "box:0,0,-0.2,10,10,0.3";
  const Mesh part = plate();
  const auto t0 = Clock::now();
  Stock stock = Stock::fromBlank(blankStr, voxel);
  std::map<int, Cutter> tools{{-1, Cutter::ball(4)}};
  SimulationOptions so;
  so.backend = Backend::Cpu;
  so.progress = false;
  Simulation sim(stock, tools, so);
  sim.run(program());
  sim.finish();
  const auto t1 = Clock::now();
  size_t target = 1'000'000;
  if (const char* e = std::getenv("VOXCAM_BENCH_MEASURE_SAMPLES")) target = size_t(std::atoll(e));
  MeasureOptions mo;
  mo.spacing = 1e-9;  // grown to fit maxSamples
  mo.maxSamples = target;
  mo.backend = b;
  const Measurer meas(stock, sim.moves(), tools, blankSdf(BlankSpec::parse(blankStr)), part, mo);
  const auto t2 = Clock::now();
  // Three runs; the metrics come from the run whose time is the median (the first CUDA run also
  // uploads the measurer's data, so it is usually the slowest, not the median). Each run's
  // samples are released before the next, as a caller that measures again would: their storage
  // (NoInitAllocator's kept blocks, core/memory.h) is then reused rather than faulted in afresh.
  // The first run's time is reported apart (first_run_s): what a one-shot `voxcam verify` sees.
  struct Run {
    double seconds;
    size_t samples;
    Measurement m;
  };
  std::vector<Run> runs;
  for (int k = 0; k < 3; ++k) {
    const auto a = Clock::now();
    Measurement m = meas.run();
    const double sec = std::chrono::duration<double>(Clock::now() - a).count();
    const size_t ns = m.samples.size();
    SampleVector().swap(m.samples);
    runs.push_back({sec, ns, std::move(m)});
  }
  const double firstRun = runs[0].seconds;
  std::sort(runs.begin(), runs.end(),
            [](const Run& x, const Run& y) { return x.seconds < y.seconds; });
  const Measurement& m = runs[1].m;
  r.seconds = runs[1].seconds;
  const double n = double(runs[1].samples);
  r.metrics = {{"samples", n},
               {"samples/s", n / r.seconds},
               {"evaluate_ms", 1e3 * m.evaluateSeconds},
               {"simulate_s", std::chrono::duration<double>(t1 - t0).count()},
               {"setup_s", std::chrono::duration<double>(t2 - t1).count()},
               {"first_run_s", firstRun},
               {"scallop_max_mm", m.scallop.max},
               {"gouge_max_mm", m.gougeMax}};
  const Measurement::Phases& ph = m.phases;
  r.metrics.push_back({"sample_ms", 1e3 * ph.sample});
  r.metrics.push_back({"uncut_ms", 1e3 * ph.uncut});
  r.metrics.push_back({"gouge_ms", 1e3 * ph.gouge});
  r.metrics.push_back({"confirm_ms", 1e3 * ph.confirm});
  r.metrics.push_back({"residual_ms", 1e3 * ph.residual});
  r.metrics.push_back({"histogram_ms", 1e3 * ph.histogram});
  if (b == Backend::Cuda) {
    r.metrics.push_back({"device_ms", 1e3 * ph.device});
    r.metrics.push_back({"correct_ms", 1e3 * ph.correct});
    r.metrics.push_back({"host_corrected", double(m.hostCorrected)});
    r.metrics.push_back({"kernel_ms", 1e3 * m.kernelSeconds});
    r.metrics.push_back({"transfer_ms", 1e3 * m.transferSeconds});
    r.metrics.push_back({"tier2_samples", double(m.deviceTier2Samples)});
    r.metrics.push_back({"host_samples", double(m.hostFallbackSamples)});
    r.note = cudaDeviceName();
  } else {
    r.metrics.push_back({"threads", double(cpuThreads())});
    r.note = std::to_string(cpuThreads()) + " threads";
  }
  return r;
}

}  // namespace

VOXCAM_BENCH("measure/1M samples ball4 0.05mm cpu") { return measureCase(Backend::Cpu); }
VOXCAM_BENCH("measure/1M samples ball4 0.05mm cuda") { return measureCase(Backend::Cuda); }
