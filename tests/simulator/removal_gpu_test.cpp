// CUDA removal equals the CPU reference on a random program (label gpu; skips without a device).
// The default CUDA pipeline (v1) makes the CPU's brick and sub-block decisions with the same
// arithmetic, so its voxels and attribution are identical; session 2's pipeline (v0, env
// VOXCAM_SIM_CUDA_V0) is allowed one quantisation step on 1/1000 of the changed voxels.
#include <gtest/gtest.h>

#include "tests/common/device.h"

#include <cmath>
#include <cstdlib>
#include <random>

#include "core/parallel.h"
#include "simulator/simulation.h"
#include "simulator/stock.h"

namespace voxcam::simulator {
namespace {

gcode::MoveList randomProgram(unsigned seed, size_t n) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(1, 19), uy(1, 14), uz(-4, 1), ua(-30, 30);
  std::uniform_int_distribution<int> kind(0, 9);
  gcode::MoveList moves;
  Vec4d p(10, 7, 3, 0);
  for (size_t i = 0; i < n; ++i) {
    gcode::Move m;
    m.line = int(i + 1);
    m.tool = 1 + int(i / (n / 3 + 1));  // three tools in turn
    m.from = p;
    const int k = kind(rng);
    if (k == 0) {
      m.kind = gcode::MoveKind::Rapid;
      m.to = Vec4d(ux(rng), uy(rng), 3, p[3]);
    } else if (k <= 2) {
      // short arcs in XY
      m.kind = gcode::MoveKind::Arc;
      m.center = Vec3d(p[0] + 1.5, p[1], p[2]);
      m.to = Vec4d(p[0] + 3, p[1], uz(rng), p[3]);
      m.cw = k == 1;
    } else if (k == 3) {
      m.kind = gcode::MoveKind::Feed;  // with A rotation
      m.to = Vec4d(p[0], p[1], p[2], ua(rng));
    } else {
      m.kind = gcode::MoveKind::Feed;
      m.to = Vec4d(ux(rng), uy(rng), uz(rng), p[3]);
    }
    m.feed = 1000;
    moves.push_back(m);
    p = m.to;
  }
  return moves;
}

// Voxel-by-voxel comparison of two stocks cut from `blank`.
struct Diff {
  size_t differ = 0, off = 0, changed = 0, moveDiff = 0;
};
Diff compare(const Stock& blank, const Stock& cpu, const Stock& gpu) {
  const Vec3i d = blank.spec().dims;
  Diff r;
  for (int k = 0; k < d.z(); ++k)
    for (int j = 0; j < d.y(); ++j)
      for (int i = 0; i < d.x(); ++i) {
        const int a = cpu.get(i, j, k), g = gpu.get(i, j, k);
        r.changed += a != blank.get(i, j, k);
        if (a != g) ++r.differ;
        if (std::abs(a - g) > 1) ++r.off;
        if (a == g && a != blank.get(i, j, k) && cpu.moveAt(i, j, k) != gpu.moveAt(i, j, k))
          ++r.moveDiff;
      }
  return r;
}

void cutWith(Stock& stock, Backend backend, const std::map<int, Cutter>& tools,
             const gcode::MoveList& moves, size_t batch) {
  SimulationOptions o;
  o.backend = backend;
  o.batchPrimitives = batch;
  Simulation sim(stock, tools, o);
  sim.run(moves);
  sim.finish();
}

TEST(RemovalGpu, CudaIdenticalToCpuOnARandomProgram) {
  VOXCAM_SKIP_WITHOUT_CUDA();
  Aabb b;
  b.extend(Vec3d(0, 0, -5));
  b.extend(Vec3d(20, 15, 0));
  const Stock blank = Stock::box(b, 0.05);
  const std::map<int, Cutter> tools = {
      {1, Cutter::ball(3)}, {2, Cutter::bull(4, 0.5)}, {3, Cutter::vee(4, 60)}};
  const gcode::MoveList moves = randomProgram(11, 300);
  Stock cpu = blank, gpu = blank;
  cutWith(cpu, Backend::Cpu, tools, moves, 700);
  cutWith(gpu, Backend::Cuda, tools, moves, 700);
  const Diff r = compare(blank, cpu, gpu);
  EXPECT_GT(r.changed, 10000u);
  EXPECT_EQ(r.differ, 0u) << "of " << r.changed << " changed voxels";
  EXPECT_EQ(r.moveDiff, 0u);
  EXPECT_EQ(cpu.insideVolume(), gpu.insideVolume());
  // The device classifies the bricks for the final compact (Stock::applyCompaction).
  EXPECT_EQ(cpu.allocatedBricks(), gpu.allocatedBricks());
}

// A second simulation on a stock that is already cut: its attribution is uploaded (not only
// kNoMove), the host keeps the slots the device does not write, and the free list of the first
// compact is in the pools.
TEST(RemovalGpu, CudaIdenticalToCpuOnACutStock) {
  VOXCAM_SKIP_WITHOUT_CUDA();
  Aabb b;
  b.extend(Vec3d(0, 0, -5));
  b.extend(Vec3d(20, 15, 0));
  const Stock blank = Stock::box(b, 0.05);
  const std::map<int, Cutter> tools = {
      {1, Cutter::ball(3)}, {2, Cutter::bull(4, 0.5)}, {3, Cutter::vee(4, 60)}};
  const gcode::MoveList moves = randomProgram(5, 300);
  const gcode::MoveList first(moves.begin(), moves.begin() + 150),
      second(moves.begin() + 150, moves.end());
  Stock cpu = blank, gpu = blank;
  cutWith(cpu, Backend::Cpu, tools, first, 700);
  cutWith(gpu, Backend::Cuda, tools, first, 700);
  cutWith(cpu, Backend::Cpu, tools, second, 500);
  cutWith(gpu, Backend::Cuda, tools, second, 500);
  const Diff r = compare(blank, cpu, gpu);
  EXPECT_GT(r.changed, 10000u);
  EXPECT_EQ(r.differ, 0u) << "of " << r.changed << " changed voxels";
  EXPECT_EQ(r.moveDiff, 0u);
  EXPECT_EQ(cpu.insideVolume(), gpu.insideVolume());
  EXPECT_EQ(cpu.allocatedBricks(), gpu.allocatedBricks());
}

// The finishing bench's situation in small: a 6 mm ball following a wavy surface in 0.1 mm
// moves over a roughed blank (fresh bricks, sub-block clears, the ball filter), several batches.
TEST(RemovalGpu, CudaIdenticalToCpuOnABallFinish) {
  VOXCAM_SKIP_WITHOUT_CUDA();
  Aabb b;
  b.extend(Vec3d(0, 0, -6));
  b.extend(Vec3d(12, 10, 0));
  const auto surf = [](double x, double y) {
    return -2.0 + 0.8 * std::sin(x / 2.0) * std::cos(y / 3.0);
  };
  const Stock blank = Stock::fromSdf(b, 0.1, 500, [&](const Vec3d& p) {
    const Vec3d q = (p - Vec3d(6, 5, -3)).cwiseAbs() - Vec3d(6, 5, 3);
    const double boxD = std::min(q.maxCoeff(), 0.0) + q.cwiseMax(0.0).norm();
    return std::max((p.z() - surf(p.x(), p.y()) - 0.4) / 1.02, boxD);
  });
  gcode::MoveList moves;
  Vec4d p(1, 1, surf(1, 1), 0);
  for (double y = 1; y <= 9; y += 0.5)
    for (double x = 1; x < 11; x += 0.1) {
      gcode::Move m;
      m.kind = gcode::MoveKind::Feed;
      m.from = p;
      m.to = Vec4d(x + 0.1, y, surf(x + 0.1, y), 0);
      m.feed = 3000;
      m.tool = 1;
      m.line = int(moves.size() + 1);
      moves.push_back(m);
      p = m.to;
    }
  const std::map<int, Cutter> tools = {{1, Cutter::ball(6)}};
  Stock cpu = blank, gpu = blank;
  cutWith(cpu, Backend::Cpu, tools, moves, 400);
  cutWith(gpu, Backend::Cuda, tools, moves, 400);
  const Diff r = compare(blank, cpu, gpu);
  EXPECT_GT(r.changed, 10000u);
  EXPECT_EQ(r.differ, 0u) << "of " << r.changed << " changed voxels";
  EXPECT_EQ(r.moveDiff, 0u);
  EXPECT_EQ(cpu.allocatedBricks(), gpu.allocatedBricks());
}

TEST(RemovalGpu, CudaEqualsCpuOnARandomProgram) {
  VOXCAM_SKIP_WITHOUT_CUDA();
  Aabb b;
  b.extend(Vec3d(0, 0, -5));
  b.extend(Vec3d(20, 15, 0));
  const Stock blank = Stock::box(b, 0.05);
  const std::map<int, Cutter> tools = {
      {1, Cutter::ball(3)}, {2, Cutter::bull(4, 0.5)}, {3, Cutter::vee(4, 60)}};
  const gcode::MoveList moves = randomProgram(7, 300);
  Stock cpu = blank, gpu = blank;
  for (auto [stock, backend] : {std::pair{&cpu, Backend::Cpu}, std::pair{&gpu, Backend::Cuda}}) {
    SimulationOptions o;
    o.backend = backend;
    o.batchPrimitives = 700;  // several batches, so residency across them is exercised
    Simulation sim(*stock, tools, o);
    sim.run(moves);
    sim.finish();
  }
  const Vec3i d = blank.spec().dims;
  size_t differ = 0, off = 0, changed = 0, moveDiff = 0;
  for (int k = 0; k < d.z(); ++k)
    for (int j = 0; j < d.y(); ++j)
      for (int i = 0; i < d.x(); ++i) {
        const int a = cpu.get(i, j, k), g = gpu.get(i, j, k);
        changed += a != blank.get(i, j, k);
        if (a != g) ++differ;
        if (std::abs(a - g) > 1) ++off;
        if (a == g && cpu.moveAt(i, j, k) != gpu.moveAt(i, j, k)) ++moveDiff;
      }
  EXPECT_GT(changed, 10000u);
  EXPECT_EQ(off, 0u) << "voxels differing by more than one quantisation step";
  EXPECT_LE(differ, changed / 1000) << "voxels differing by one step";
  EXPECT_LE(moveDiff, changed / 1000);
  EXPECT_NEAR(cpu.insideVolume(), gpu.insideVolume(), 1e-3);
}

// Session 2's pipeline, kept for timing (VOXCAM_SIM_CUDA_V0=1), on the same program.
TEST(RemovalGpu, CudaV0EqualsCpuOnARandomProgram) {
  VOXCAM_SKIP_WITHOUT_CUDA();
  Aabb b;
  b.extend(Vec3d(0, 0, -5));
  b.extend(Vec3d(20, 15, 0));
  const Stock blank = Stock::box(b, 0.05);
  const std::map<int, Cutter> tools = {
      {1, Cutter::ball(3)}, {2, Cutter::bull(4, 0.5)}, {3, Cutter::vee(4, 60)}};
  const gcode::MoveList moves = randomProgram(7, 300);
  Stock cpu = blank, gpu = blank;
  cutWith(cpu, Backend::Cpu, tools, moves, 700);
  setenv("VOXCAM_SIM_CUDA_V0", "1", 1);
  cutWith(gpu, Backend::Cuda, tools, moves, 700);
  unsetenv("VOXCAM_SIM_CUDA_V0");
  const Diff r = compare(blank, cpu, gpu);
  EXPECT_GT(r.changed, 10000u);
  EXPECT_EQ(r.off, 0u);
  EXPECT_LE(r.differ, r.changed / 1000);
}

}  // namespace
}  // namespace voxcam::simulator
