// Material removal (issue 5): a 3-axis finishing program of short moves (0.1 mm) with a 6 mm ball
// on a roughed 100×100×50 mm blank at 0.1 mm voxels, and a roughing program clearing a pocket,
// on the CPU (moves/s; the finishing move count is scaled down for 2 cores) and on CUDA when a
// device is present. Host memory is the stock's (table + byte pool + attribution pool).
#include <chrono>
#include <cmath>
#include <cstdlib>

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

struct Timed {
  double seconds = 0;
  double removed = 0;
  size_t memory = 0;
};

Timed runOn(Backend b, Stock stock, const gcode::MoveList& moves, const Cutter& c) {
  SimulationOptions o;
  o.backend = b;
  o.progress = false;
  const double before = stock.insideVolume();
  const auto t0 = std::chrono::steady_clock::now();
  {
    Simulation sim(stock, {{1, c}}, o);
    sim.run(moves);
    sim.finish();
  }
  Timed t;
  t.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  t.removed = before - stock.insideVolume();
  t.memory = stock.memoryBytes();
  return t;
}

size_t finishMoves(bool gpu) {
  if (const char* e = std::getenv("VOXCAM_BENCH_SIM_MOVES")) return size_t(std::atoll(e));
  return gpu ? 1000000 : 50000;
}

bench::BenchResult finishCase(Backend b) {
  bench::BenchResult r;
  if (b == Backend::Cuda && !cudaAvailable()) {
    r.skipped = true;
    r.note = cudaBuilt() ? "no CUDA device" : "built without CUDA";
    return r;
  }
  const size_t n = finishMoves(b == Backend::Cuda);
  const gcode::MoveList moves = finishing(n);
  const Timed t = runOn(b, roughedBlank(0.1), moves, Cutter::ball(6));
  r.seconds = t.seconds;
  r.metrics = {{"moves", double(n)},
               {"moves/s", double(n) / t.seconds},
               {"s per 1M moves", 1e6 / (double(n) / t.seconds)},
               {"stock MB", double(t.memory) / 1048576.0},
               {"removed mm3", t.removed}};
  r.note = b == Backend::Cuda ? cudaDeviceName() : std::to_string(cpuThreads()) + " threads";
  return r;
}

bench::BenchResult roughCase(Backend b) {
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
  const Timed t = runOn(b, Stock::box(box, 0.1), moves, Cutter::flat(10));
  r.seconds = t.seconds;
  r.metrics = {{"moves", double(moves.size())},
               {"removed mm3", t.removed},
               {"stock MB", double(t.memory) / 1048576.0}};
  r.note = b == Backend::Cuda ? cudaDeviceName() : std::to_string(cpuThreads()) + " threads";
  return r;
}

}  // namespace

VOXCAM_BENCH("sim/finish ball6 0.1mm cpu") { return finishCase(Backend::Cpu); }
VOXCAM_BENCH("sim/finish ball6 0.1mm cuda") { return finishCase(Backend::Cuda); }
VOXCAM_BENCH("sim/rough flat10 0.1mm cpu") { return roughCase(Backend::Cpu); }
VOXCAM_BENCH("sim/rough flat10 0.1mm cuda") { return roughCase(Backend::Cuda); }
