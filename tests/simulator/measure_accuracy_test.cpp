// Accuracy of the measurement against analytic truths (issue 6), each at 0.1 and 0.05 mm voxels and
// with the program and part shifted by 0, 0.37 and 0.5 voxel against the grid (the blank, hence the
// grid, stays put), so no feature sits on the grid. Every case also checks the stated uncertainty
// (Measurement::uncertainty, 0.0207 voxel): |measured − analytic| <= uncertainty. The cases and
// their checks live in measure_test_util.h (measure_gpu_test runs them on the CUDA backend); here
// they run on the CPU.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "simulator/measure.h"
#include "tests/simulator/measure_test_util.h"

namespace voxcam::simulator {
namespace {

using testutil::AccuracyCase;
using testutil::Cut;

const double kVoxels[] = {0.1, 0.05};
const double kOffsets[] = {0.0, 0.37, 0.5};

Measurement measureCpu(const AccuracyCase& c, double voxel) {
  MeasureOptions mo = c.mo;
  mo.backend = Backend::Cpu;
  const Cut cut(c.prog, c.tool, c.blank, voxel, c.part, mo);
  return cut.measurer->run();
}

TEST(MeasureAccuracy, BallScallopOnFlatFloorAndConvergence) {
  double worst[2] = {0, 0};
  for (int vi = 0; vi < 2; ++vi) {
    const double voxel = kVoxels[vi];
    for (const double off : kOffsets) {
      const Measurement m = measureCpu(testutil::ballScallopCase(voxel, off), voxel);
      if (getenv("MEASURE_DEBUG"))
        for (const SurfaceSample& q : m.samples)
          if (!(q.flags & kSampleUncut) && q.deviation > 0.03)
            std::printf("  dbg p %.4f %.4f %.4f n %.2f %.2f %.2f dev %.5f flags %d move %u\n",
                        q.p.x(), q.p.y(), q.p.z(), q.n.x(), q.n.y(), q.n.z(), q.deviation, q.flags,
                        q.move);
      double err = 0;
      testutil::checkBallScallop(m, voxel, off, &err);
      worst[vi] = std::max(worst[vi], err);
    }
  }
  // Converges: the error at 0.05 mm is no larger than at 0.1 mm (both far below the bound).
  std::printf("ball scallop worst |max error|: %.2e at 0.1, %.2e at 0.05\n", worst[0], worst[1]);
  EXPECT_LE(worst[1], worst[0] + 1e-5);
}

TEST(MeasureAccuracy, PlungeOf20MicronsFoundWithItsLine) {
  for (const double voxel : kVoxels)
    for (const double off : kOffsets) {
      const AccuracyCase c = testutil::plungeCase(voxel, off);
      testutil::checkPlunge(measureCpu(c, voxel), voxel, off, c.plungeLine);
    }
}

TEST(MeasureAccuracy, RoughingAllowanceResidual) {
  for (const double voxel : kVoxels)
    for (const double off : kOffsets)
      testutil::checkAllowance(measureCpu(testutil::allowanceCase(voxel, off), voxel), voxel, off);
}

TEST(MeasureAccuracy, NoFalseGougeOnSphere) {
  for (const double voxel : kVoxels)
    for (const double off : {0.0, 0.37})
      testutil::checkSphere(measureCpu(testutil::sphereCase(voxel, off), voxel), voxel, off);
}

TEST(MeasureAccuracy, FourAxisCylinderScallop) {
  for (const double voxel : kVoxels)
    for (const double off : {0.0, 0.37}) {
      const AccuracyCase c = testutil::fourAxisCase(voxel, off);
      MeasureOptions mo = c.mo;
      mo.backend = Backend::Cpu;
      const auto t0 = std::chrono::steady_clock::now();
      Cut cut(c.prog, c.tool, c.blank, voxel, c.part, mo);
      const auto t1 = std::chrono::steady_clock::now();
      const Measurement m = cut.measurer->run();
      const auto t2 = std::chrono::steady_clock::now();
      std::printf(
          "  4-axis: simulate+setup %.2f s, measure %.2f s, %zu samples, %zu refine evals\n",
          std::chrono::duration<double>(t1 - t0).count(),
          std::chrono::duration<double>(t2 - t1).count(), m.samples.size(), m.refinedEvaluations);
      testutil::checkFourAxis(m, voxel, off);
    }
}

}  // namespace
}  // namespace voxcam::simulator
