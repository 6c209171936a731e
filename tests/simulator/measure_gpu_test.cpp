// The measurement's CUDA backend (label gpu; skips without a device): the accuracy cases of
// measure_accuracy_test (measure_test_util.h) measured on the CUDA backend give the CPU's numbers
// sample for sample (within 1e-9 mm: both run measure_impl.h, the kernel without FMA) and pass the
// same analytic checks.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/parallel.h"
#include "simulator/measure.h"
#include "tests/common/device.h"
#include "tests/simulator/measure_test_util.h"

namespace voxcam::simulator {
namespace {

using testutil::AccuracyCase;
using testutil::Cut;

constexpr double kAgree = 1e-9;  // mm

// Simulates the case once, measures it on the CPU and on CUDA, checks that they agree and returns
// the CUDA measurement.
Measurement measureBoth(const AccuracyCase& c, double voxel) {
  MeasureOptions mc = c.mo;
  mc.backend = Backend::Cpu;
  const Cut cut(c.prog, c.tool, c.blank, voxel, c.part, mc);
  const Measurement cpu = cut.measurer->run();
  MeasureOptions mg = c.mo;
  mg.backend = Backend::Cuda;
  const Measurer gpuMeasurer(*cut.stock, cut.sim->moves(), cut.tools, blankSdf(cut.blank), cut.part,
                             mg);
  const Measurement gpu = gpuMeasurer.run();
  EXPECT_EQ(gpu.backend, Backend::Cuda);
  EXPECT_EQ(cpu.backend, Backend::Cpu);
  EXPECT_EQ(cpu.samples.size(), gpu.samples.size());
  double worst = 0;
  size_t moveDiff = 0, flagDiff = 0;
  for (size_t i = 0; i < std::min(cpu.samples.size(), gpu.samples.size()); ++i) {
    const SurfaceSample &a = cpu.samples[i], &b = gpu.samples[i];
    worst = std::max(worst, std::abs(a.deviation - b.deviation));
    moveDiff += a.move != b.move;
    flagDiff += a.flags != b.flags;
  }
  std::printf(
      "  cpu vs cuda: %zu samples, worst |diff| %.2e mm, move diffs %zu, flag diffs %zu; "
      "cuda kernel %.3f ms, transfers %.3f ms, per-sample pass %.3f ms (cpu %.3f ms); tier-2 "
      "%zu, host %zu; residual checks left to the host %zu\n",
      cpu.samples.size(), worst, moveDiff, flagDiff, 1e3 * gpu.kernelSeconds,
      1e3 * gpu.transferSeconds, 1e3 * gpu.evaluateSeconds, 1e3 * cpu.evaluateSeconds,
      gpu.deviceTier2Samples, gpu.hostFallbackSamples, gpu.hostCorrected);
  EXPECT_LE(worst, kAgree);
  EXPECT_EQ(moveDiff, 0u);
  EXPECT_EQ(flagDiff, 0u);
  EXPECT_NEAR(cpu.gougeMax, gpu.gougeMax, kAgree);
  EXPECT_NEAR(cpu.scallop.max, gpu.scallop.max, kAgree);
  EXPECT_NEAR(cpu.scallop.mean, gpu.scallop.mean, kAgree);
  EXPECT_NEAR(cpu.residual.max, gpu.residual.max, kAgree);
  EXPECT_EQ(cpu.gouges.size(), gpu.gouges.size());
  return gpu;
}


TEST(MeasureGpu, BallScallopMatchesCpuAndAnalytic) {
  VOXCAM_SKIP_WITHOUT_CUDA();
  for (const double voxel : {0.1, 0.05})
    for (const double off : {0.0, 0.37}) {
      const Measurement m = measureBoth(testutil::ballScallopCase(voxel, off), voxel);
      testutil::checkBallScallop(m, voxel, off, nullptr);
    }
}

TEST(MeasureGpu, PlungeMatchesCpuAndAnalytic) {
  VOXCAM_SKIP_WITHOUT_CUDA();
  for (const double voxel : {0.1, 0.05}) {
    const double off = 0.37;
    const AccuracyCase c = testutil::plungeCase(voxel, off);
    testutil::checkPlunge(measureBoth(c, voxel), voxel, off, c.plungeLine);
  }
}

TEST(MeasureGpu, AllowanceMatchesCpuAndAnalytic) {
  VOXCAM_SKIP_WITHOUT_CUDA();
  for (const double voxel : {0.1, 0.05}) {
    const double off = 0.5;
    testutil::checkAllowance(measureBoth(testutil::allowanceCase(voxel, off), voxel), voxel, off);
  }
}

TEST(MeasureGpu, SphereNoFalseGougeMatchesCpu) {
  VOXCAM_SKIP_WITHOUT_CUDA();
  for (const double voxel : {0.1, 0.05}) {
    const double off = 0.37;
    testutil::checkSphere(measureBoth(testutil::sphereCase(voxel, off), voxel), voxel, off);
  }
}

TEST(MeasureGpu, FourAxisCylinderMatchesCpuAndAnalytic) {
  VOXCAM_SKIP_WITHOUT_CUDA();
  const double voxel = 0.1, off = 0.37;
  testutil::checkFourAxis(measureBoth(testutil::fourAxisCase(voxel, off), voxel), voxel, off);
}

// B about Y (measure_test_util.h): the side facing at B90 with its planted 40 µm plunge, on both
// backends (the removal and the measurement turn the frame about Y alike).
TEST(MeasureGpu, BAxisFacingGougeMatchesCpu) {
  VOXCAM_SKIP_WITHOUT_CUDA();
  AccuracyCase c;
  c.prog = testutil::bAxisFacingMoves(true);
  c.tool = "flat:4";
  c.blank = testutil::kBAxisBlank;
  c.part = testutil::bAxisPart();
  const Measurement m = measureBoth(c, 0.1);
  EXPECT_NEAR(m.gougeMax, 0.04, 0.002);
  ASSERT_FALSE(m.gouges.empty());
  EXPECT_NEAR(m.gouges[0].at.x(), 3.0, 0.05);  // on the +X face: R_y(90°)·tip
}

// L-shaped part (floor z = 0 for y < 4, a wall y = 4 up to z = 2), as in measure_test.cpp.
Mesh lPart() {
  const double P[6][2] = {{0, -1}, {6, -1}, {6, 2}, {4, 2}, {4, 0}, {0, 0}};  // CCW in (y, z)
  Mesh m;
  for (int e = 0; e < 2; ++e)
    for (const auto& q : P) m.vertices.emplace_back(e ? 6.0 : 0.0, q[0], q[1]);
  for (int i = 0; i < 6; ++i) {
    const int a0 = i, b0 = (i + 1) % 6, a1 = 6 + i, b1 = 6 + (i + 1) % 6;
    m.triangles.emplace_back(a0, b0, b1);
    m.triangles.emplace_back(a0, b1, a1);
  }
  const int fan[4][2] = {{5, 0}, {0, 1}, {1, 2}, {2, 3}};
  for (const auto& f : fan) {
    m.triangles.emplace_back(6 + 4, 6 + f[0], 6 + f[1]);
    m.triangles.emplace_back(4, f[1], f[0]);
  }
  return m;
}

// Stock left along the L's inner wall: the residuals the host's Voronoi-cell check corrects.
// The device's pre-filter (measure_post_cuda.h) must leave every one of them to the host, so the
// CUDA measurement still equals the CPU's sample for sample, while sparing most residual samples.
TEST(MeasureGpu, ConcaveCornerResidualMatchesCpu) {
  VOXCAM_SKIP_WITHOUT_CUDA();
  AccuracyCase c;
  c.prog.rapid(-2, -1, 3);
  for (int k = 0; k <= 8; ++k) {
    const double y = std::min(-1 + 0.5 * k, 2.6);
    c.prog.rapid(-2, y, 3);
    c.prog.feed(-2, y, 0.3);
    c.prog.feed(8, y, 0.3);
    c.prog.rapid(8, y, 3);
  }
  c.tool = "flat:2";
  c.blank = "box:0,0,-1,6,6,2";
  c.part = lPart();
  const Measurement m = measureBoth(c, 0.1);
  EXPECT_GT(m.hostCorrected, 0u);
  EXPECT_LT(m.hostCorrected, m.samples.size() / 4);
}

// Auto takes CUDA exactly when a device is present.
TEST(MeasureGpu, AutoPicksCudaWhenPresent) {
  const double voxel = 0.1;
  AccuracyCase c = testutil::allowanceCase(voxel, 0);
  c.mo.backend = Backend::Auto;
  const Cut cut(c.prog, c.tool, c.blank, voxel, c.part, c.mo);
  const Measurement m = cut.measurer->run();
  EXPECT_EQ(m.backend, cudaAvailable() ? Backend::Cuda : Backend::Cpu);
  if (!cudaAvailable()) {
    EXPECT_EQ(m.kernelSeconds, 0.0);
  }
}

}  // namespace
}  // namespace voxcam::simulator
