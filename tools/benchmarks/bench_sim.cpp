// Material removal (issue 5): a 3-axis finishing program of short moves (0.1 mm) with a 6 mm ball
// on a roughed 100×100×50 mm blank at 0.1 mm voxels, and a roughing program clearing a pocket,
// on the CPU (moves/s; the finishing move count is scaled down for 2 cores) and on CUDA when a
// device is present. Host memory is the stock's (table + byte pool + attribution pool) and the
// process's peak resident set (getrusage ru_maxrss: the peak of the whole run so far, so a case
// run after a bigger one reports that one's peak; run a case alone for its own).
// The CPU finishing cases run fewer moves than 1M (VOXCAM_BENCH_SIM_MOVES overrides) and scale:
// the moves of the raster are alike (0.1 mm steps along X at 0.5 mm stepover over the same
// gentle surface), so time per move is flat along the program. "cpu s" is the process CPU time
// of the measured region (user + system, all threads): on a shared machine wall time also counts
// other people's work, while cpu s / threads is what an idle machine of this size would take.
// "cpu s per 1M / threads" scales the CPU time of run() to 1M moves and adds setup and finish
// (the final compact) once, as a 1M-move job has them once; before session 4 the whole CPU time
// was scaled, which counted the compact 20-50 times at 50k/20k moves.
// CUDA cases: a small warm-up simulation first (context, module load: not per job work), then
// the timed run with VOXCAM_SIM_CUDA_PROFILE=1 (per-phase device times on stderr, removal_cuda.cu);
// "s per 1M moves" is the whole job (upload, cut, download + host compact), "run s per 1M" the cut
// alone. The "v0" cases run session 2's CUDA pipeline (VOXCAM_SIM_CUDA_V0) for a before/after pair
// in one process.
#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstdio>

#include "core/cutter.h"
#include "core/parallel.h"
#include "simulator/simulation.h"
#include "simulator/stock.h"
#include "tools/benchmarks/bench.h"

namespace {

using namespace voxcam;
using namespace voxcam::simulator;

// The finished surface: gentle waves 2 mm deep under the blank's top (z = 0).
double surface(double x, double y) {
  return -3.0 + 1.0 * std::sin(x / 8.0) * std::cos(y / 11.0);
}

// The blank after roughing: 0.3 mm allowance over the surface (approximate SDF, Lipschitz < 1).
Stock roughedBlank(double voxel) {
  Aabb b;
  b.extend(Vec3d(0, 0, -50));
  b.extend(Vec3d(100, 100, 0));
  return Stock::fromSdf(b, voxel, 2 * 100 * 100 + 4 * 100 * 50, [](const Vec3d& p) {
    const double top = surface(p.x(), p.y()) + 0.3;
    const double zUp = (p.z() - top) / 1.02;
    const Vec3d q = (p - Vec3d(50, 50, -25)).cwiseAbs() - Vec3d(50, 50, 25);
    const double boxD = std::min(q.maxCoeff(), 0.0) + q.cwiseMax(0.0).norm();
    return std::max(zUp, boxD);
  });
}

// Raster of `n` moves of 0.1 mm along X, the ball tip on the surface (a ball-end finishing pass
// that follows the surface; the stepover is 0.5 mm).
gcode::MoveList finishing(size_t n) {
  gcode::MoveList moves;
  moves.reserve(n);
  const double step = 0.1, stepover = 0.5;
  size_t row = 0;
  Vec4d p(2, 2, surface(2, 2), 0);
  while (moves.size() < n) {
    const double y = 2 + stepover * double(row);
    for (double x = 2; x < 98 && moves.size() < n; x += step) {
      gcode::Move m;
      m.kind = gcode::MoveKind::Feed;
      m.from = p;
      m.to = Vec4d(x + step, y, surface(x + step, y), 0);
      m.feed = 3000;
      m.tool = 1;
      m.line = int(moves.size() + 1);
      moves.push_back(m);
      p = m.to;
    }
    ++row;
    const Vec4d next(2, 2 + stepover * double(row), 0, 0);
    gcode::Move m;
    m.kind = gcode::MoveKind::Feed;  // link at depth along the surface (keeps the count honest)
    m.from = p;
    m.to = Vec4d(next[0], next[1], surface(next[0], next[1]), 0);
    m.feed = 3000;
    m.tool = 1;
    m.line = int(moves.size() + 1);
    if (moves.size() < n) moves.push_back(m);
    p = m.to;
  }
  return moves;
}

// Roughing: a flat 10 mm clears a 80×80 pocket 12 mm deep in 2 mm layers at 6 mm stepover.
gcode::MoveList roughing() {
  gcode::MoveList moves;
  Vec4d p(10, 10, 5, 0);
  auto add = [&](gcode::MoveKind k, Vec4d to) {
    gcode::Move m;
    m.kind = k;
    m.from = p;
    m.to = to;
    m.feed = k == gcode::MoveKind::Rapid ? 0 : 2000;
    m.tool = 1;
    m.line = int(moves.size() + 1);
    moves.push_back(m);
    p = to;
  };
  for (double z = -2; z >= -12; z -= 2) {
    add(gcode::MoveKind::Rapid, Vec4d(10, 10, 2, 0));
    add(gcode::MoveKind::Feed, Vec4d(10, 10, z, 0));
    bool fwd = true;
    for (double y = 10; y <= 90; y += 6) {
      add(gcode::MoveKind::Feed, Vec4d(p[0], y, z, 0));
      add(gcode::MoveKind::Feed, Vec4d(fwd ? 90 : 10, y, z, 0));
      fwd = !fwd;
    }
  }
  return moves;
}

double cpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec) +
         double(u.ru_stime.tv_sec) + 1e-6 * double(u.ru_stime.tv_usec);
}

double peakRssMb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_maxrss) / 1024.0;  // KiB on Linux
}

struct Timed {
  double seconds = 0;
  double cpu = 0;
  double setup = 0, run = 0, finish = 0;  // construction, run(), finish()
  double cpuRun = 0;                       // process CPU time of run() alone
  double removed = 0;
  size_t memory = 0;
};

// `moves` by value: the job hands the interpreter's list to the simulation (job_common.cpp,
// Simulation::run(MoveList&&)), so the timed region holds no copy of it (until issue 5 it
// copied the 1M moves, 160 MB, inside run()).
Timed runOn(Backend b, Stock stock, gcode::MoveList moves, const Cutter& c, bool collisions = true,
            bool engagement = false) {
  SimulationOptions o;
  o.backend = b;
  o.progress = false;
  o.collisions = collisions;
  o.engagement = engagement;  // issue 25: per-move engagement recorded while cutting
  const double before = stock.insideVolume();
  using Clock = std::chrono::steady_clock;
  const auto since = [](Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
  };
  const auto t0 = Clock::now();
  const double c0 = cpuSeconds();
  Timed t;
  {
    Simulation sim(stock, {{1, c}}, o);  // CUDA: uploads the stock
    t.setup = since(t0);
    const auto t1 = Clock::now();
    const double cr = cpuSeconds();
    sim.run(std::move(moves));
    t.run = since(t1);
    t.cpuRun = cpuSeconds() - cr;
    const auto t2 = Clock::now();
    sim.finish();  // CUDA: downloads the stock; compacts on the host
    t.finish = since(t2);
  }
  t.seconds = since(t0);
  t.cpu = cpuSeconds() - c0;
  t.removed = before - stock.insideVolume();
  t.memory = stock.memoryBytes();
  return t;
}

size_t finishMoves(bool gpu, double voxel) {
  if (const char* e = std::getenv("VOXCAM_BENCH_SIM_MOVES")) return size_t(std::atoll(e));
  if (gpu) return 1000000;
  return voxel < 0.075 ? 20000 : 50000;
}

// Creates the CUDA context and loads the kernels once, outside the timed region.
void warmCuda() {
  static bool done = false;
  if (done) return;
  done = true;
  Aabb box;
  box.extend(Vec3d(0, 0, -5));
  box.extend(Vec3d(10, 10, 0));
  Stock s = Stock::box(box, 0.1);
  gcode::MoveList moves;
  gcode::Move m;
  m.kind = gcode::MoveKind::Feed;
  m.from = Vec4d(1, 1, -1, 0);
  m.to = Vec4d(9, 9, -2, 0);
  m.feed = 1000;
  m.tool = 1;
  moves.push_back(m);
  SimulationOptions o;
  o.backend = Backend::Cuda;
  o.progress = false;
  Simulation sim(s, {{1, Cutter::ball(6)}}, o);
  sim.run(moves);
  sim.finish();
}

// Sets an environment variable for one case and restores it.
struct ScopedEnv {
  const char* name;
  bool had;
  std::string old;
  ScopedEnv(const char* n, const char* value) : name(n), had(std::getenv(n) != nullptr) {
    if (had) old = std::getenv(n);
    if (value)
      setenv(n, value, 1);
    else
      unsetenv(n);
  }
  ~ScopedEnv() {
    if (had)
      setenv(name, old.c_str(), 1);
    else
      unsetenv(name);
  }
};

// Collision checking variants of the finishing case (issue 20): "nocheck" turns the checks off,
// "holder" adds an ER32 holder at the default stick-out (36 mm: far above the stock, one box test
// per primitive), "holder near" a 6 mm stick-out whose holder nose runs 2–4 mm above the blank's
// top, so every primitive is checked against the stock (the worst case: no collision, all work).
enum class Check { Default, Off, Holder, HolderNear };

Cutter finishTool(Check k) {
  switch (k) {
    case Check::Holder:
      return Cutter::parse(R"({"type": "ball", "D": 6, "holder": "ER32"})");
    case Check::HolderNear:
      return Cutter::parse(R"({"type": "ball", "D": 6, "flute": 4, "stickout": 6,
                               "holder": "ER32"})");
    default:
      return Cutter::ball(6);
  }
}

bench::BenchResult finishCase(Backend b, double voxel, bool v0 = false,
                              Check check = Check::Default, bool engagement = false) {
  bench::BenchResult r;
  if (b == Backend::Cuda && !cudaAvailable()) {
    r.skipped = true;
    r.note = cudaBuilt() ? "no CUDA device" : "built without CUDA";
    return r;
  }
  const size_t n = finishMoves(b == Backend::Cuda, voxel);
  const gcode::MoveList moves = finishing(n);
  Stock blank = roughedBlank(voxel);
  if (b == Backend::Cuda) warmCuda();
  const ScopedEnv pipeline("VOXCAM_SIM_CUDA_V0", v0 ? "1" : nullptr);
  const ScopedEnv profile("VOXCAM_SIM_CUDA_PROFILE",
                          b == Backend::Cuda ? "1" : std::getenv("VOXCAM_SIM_CUDA_PROFILE"));
  if (b == Backend::Cuda)
    std::fprintf(stderr, "[sim cuda] case finish %.2f mm, %zu moves%s\n", voxel, n,
                 v0 ? " (v0)" : "");
  const Timed t =
      runOn(b, std::move(blank), moves, finishTool(check), check != Check::Off, engagement);
  const double perMove = t.seconds / double(n);
  r.seconds = t.seconds;
  r.metrics = {{"moves", double(n)},
               {"moves/s", double(n) / t.seconds},
               {"s per 1M moves", 1e6 * perMove},
               {"run s per 1M", 1e6 * t.run / double(n)},
               {"stock MB", double(t.memory) / 1048576.0},
               {"peak RSS MB", peakRssMb()},
               {"removed mm3", t.removed},
               {"setup s", t.setup},
               {"run s", t.run},
               {"finish s", t.finish}};
  if (b == Backend::Cpu) {
    r.metrics.push_back({"cpu s", t.cpu});
    // The cut scales with the moves; setup and finish (the final compact) happen once per job.
    const double fixedCpu = t.cpu - t.cpuRun;
    r.metrics.push_back({"cpu s per 1M / threads",
                         (1e6 * t.cpuRun / double(n) + fixedCpu) / cpuThreads()});
    r.metrics.push_back({"run cpu s per 1M / threads", 1e6 * t.cpuRun / double(n) / cpuThreads()});
    r.metrics.push_back({"setup+finish cpu s", fixedCpu});
  }
  r.note = b == Backend::Cuda ? cudaDeviceName() : std::to_string(cpuThreads()) + " threads";
  return r;
}

bench::BenchResult roughCase(Backend b, bool engagement = false) {
  bench::BenchResult r;
  if (b == Backend::Cuda && !cudaAvailable()) {
    r.skipped = true;
    r.note = cudaBuilt() ? "no CUDA device" : "built without CUDA";
    return r;
  }
  Aabb box;
  box.extend(Vec3d(0, 0, -50));
  box.extend(Vec3d(100, 100, 0));
  const gcode::MoveList moves = roughing();
  if (b == Backend::Cuda) warmCuda();
  const Timed t = runOn(b, Stock::box(box, 0.1), moves, Cutter::flat(10), true, engagement);
  r.seconds = t.seconds;
  r.metrics = {{"moves", double(moves.size())},
               {"removed mm3", t.removed},
               {"stock MB", double(t.memory) / 1048576.0},
               {"peak RSS MB", peakRssMb()}};
  if (b == Backend::Cpu) r.metrics.push_back({"cpu s", t.cpu});
  r.note = b == Backend::Cuda ? cudaDeviceName() : std::to_string(cpuThreads()) + " threads";
  return r;
}

}  // namespace

VOXCAM_BENCH("sim/finish ball6 0.1mm cpu") { return finishCase(Backend::Cpu, 0.1); }
VOXCAM_BENCH("sim/finish ball6 0.1mm cuda") { return finishCase(Backend::Cuda, 0.1); }
VOXCAM_BENCH("sim/finish ball6 0.1mm cuda v0") { return finishCase(Backend::Cuda, 0.1, true); }
VOXCAM_BENCH("sim/finish ball6 0.1mm cpu nocheck") {
  return finishCase(Backend::Cpu, 0.1, false, Check::Off);
}
VOXCAM_BENCH("sim/finish ball6 0.1mm cpu holder") {
  return finishCase(Backend::Cpu, 0.1, false, Check::Holder);
}
VOXCAM_BENCH("sim/finish ball6 0.1mm cpu holder near") {
  return finishCase(Backend::Cpu, 0.1, false, Check::HolderNear);
}
VOXCAM_BENCH("sim/finish ball6 0.1mm cuda nocheck") {
  return finishCase(Backend::Cuda, 0.1, false, Check::Off);
}
VOXCAM_BENCH("sim/finish ball6 0.1mm cuda holder") {
  return finishCase(Backend::Cuda, 0.1, false, Check::Holder);
}
VOXCAM_BENCH("sim/finish ball6 0.1mm cuda holder near") {
  return finishCase(Backend::Cuda, 0.1, false, Check::HolderNear);
}
VOXCAM_BENCH("sim/finish ball6 0.05mm cpu") { return finishCase(Backend::Cpu, 0.05); }
VOXCAM_BENCH("sim/finish ball6 0.05mm cuda") { return finishCase(Backend::Cuda, 0.05); }
VOXCAM_BENCH("sim/finish ball6 0.05mm cuda v0") { return finishCase(Backend::Cuda, 0.05, true); }
VOXCAM_BENCH("sim/rough flat10 0.1mm cpu") { return roughCase(Backend::Cpu); }
VOXCAM_BENCH("sim/rough flat10 0.1mm cuda") { return roughCase(Backend::Cuda); }
// Issue 25: the engagement pass's overhead (compare with the cases above in the same run).
VOXCAM_BENCH("sim/finish ball6 0.1mm cpu engagement") {
  return finishCase(Backend::Cpu, 0.1, false, Check::Default, true);
}
VOXCAM_BENCH("sim/rough flat10 0.1mm cpu engagement") { return roughCase(Backend::Cpu, true); }
