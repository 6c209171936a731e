// The measurement's CUDA backend (label gpu; skips without a device): the accuracy cases of
// measure_accuracy_test (measure_test_util.h) measured on the CUDA backend give the CPU's numbers
// sample for sample (within 1e-9 mm: both run measure_impl.h, the kernel without FMA) and pass the
// same analytic checks.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "core/parallel.h"
#include "simulator/measure.h"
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
      "%zu, host %zu\n",
      cpu.samples.size(), worst, moveDiff, flagDiff, 1e3 * gpu.kernelSeconds,
      1e3 * gpu.transferSeconds, 1e3 * gpu.evaluateSeconds, 1e3 * cpu.evaluateSeconds,
      gpu.deviceTier2Samples, gpu.hostFallbackSamples);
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

#define SKIP_WITHOUT_DEVICE() \
  if (!cudaAvailable()) GTEST_SKIP() << (cudaBuilt() ? "no CUDA device" : "built without CUDA")

TEST(MeasureGpu, BallScallopMatchesCpuAndAnalytic) {
  SKIP_WITHOUT_DEVICE();
  for (const double voxel : {0.1, 0.05})
    for (const double off : {0.0, 0.37}) {
      const Measurement m = measureBoth(testutil::ballScallopCase(voxel, off), voxel);
      testutil::checkBallScallop(m, voxel, off, nullptr);
    }
}

TEST(MeasureGpu, PlungeMatchesCpuAndAnalytic) {
  SKIP_WITHOUT_DEVICE();
  for (const double voxel : {0.1, 0.05}) {
    const double off = 0.37;
    const AccuracyCase c = testutil::plungeCase(voxel, off);
    testutil::checkPlunge(measureBoth(c, voxel), voxel, off, c.plungeLine);
  }
}

TEST(MeasureGpu, AllowanceMatchesCpuAndAnalytic) {
  SKIP_WITHOUT_DEVICE();
  for (const double voxel : {0.1, 0.05}) {
    const double off = 0.5;
    testutil::checkAllowance(measureBoth(testutil::allowanceCase(voxel, off), voxel), voxel, off);
  }
}

TEST(MeasureGpu, SphereNoFalseGougeMatchesCpu) {
  SKIP_WITHOUT_DEVICE();
  for (const double voxel : {0.1, 0.05}) {
    const double off = 0.37;
    testutil::checkSphere(measureBoth(testutil::sphereCase(voxel, off), voxel), voxel, off);
  }
}

TEST(MeasureGpu, FourAxisCylinderMatchesCpuAndAnalytic) {
  SKIP_WITHOUT_DEVICE();
  const double voxel = 0.1, off = 0.37;
  testutil::checkFourAxis(measureBoth(testutil::fourAxisCase(voxel, off), voxel), voxel, off);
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
