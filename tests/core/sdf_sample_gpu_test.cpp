// CUDA sampleBatch against the CPU reference on random points (runs on the device machine).
#include <gtest/gtest.h>

#include "tests/common/device.h"

#include <cmath>
#include <random>

#include "core/parallel.h"
#include "core/sdf_sample.h"

namespace voxcam {
namespace {

TEST(SdfSampleGpu, CudaMatchesCpuOnRandomPoints) {
  VOXCAM_SKIP_WITHOUT_CUDA();
  // A sphere and a box (union by min) so allocated, inside and outside bricks all occur.
  Aabb box;
  box.extend(Vec3d(-6, -6, -6));
  box.extend(Vec3d(6, 6, 6));
  const GridSpec spec = GridSpec::covering(box, 0.2, 1.0);
  const SdfGrid grid = SdfGrid::fromSdf(spec, [](const Vec3d& p) {
    const double sphere = (p - Vec3d(-1, 0, 0)).norm() - 4.0;
    const Vec3d q = (p - Vec3d(2.5, 0, 0)).cwiseAbs() - Vec3d(2, 2, 2);
    const double cube = q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
    return std::min(sphere, cube);
  });
  ASSERT_GT(grid.allocatedBricks(), 0u);

  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-8, 8);  // some points outside the grid too
  std::vector<Vec3d> pts(200000);
  for (auto& p : pts) p = Vec3d(u(rng), u(rng), u(rng));
  // And points exactly on voxel centres and brick borders.
  for (int i = 0; i < 1000; ++i) pts.push_back(spec.worldOf(Vec3d(8 * (i % 8), i % 50, 8)));

  const auto cpu = sampleBatch(grid, pts, Backend::Cpu);
  const auto gpu = sampleBatch(grid, pts, Backend::Cuda);
  ASSERT_EQ(cpu.size(), pts.size());
  ASSERT_EQ(gpu.size(), pts.size());
  double maxDiff = 0;
  size_t nonzero = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    maxDiff = std::max(maxDiff, double(std::abs(cpu[i] - gpu[i])));
    nonzero += cpu[i] > 0 && cpu[i] < 255;
  }
  EXPECT_LE(maxDiff, 1e-4) << "on " << cudaDeviceName();
  EXPECT_GT(nonzero, 1000u);  // the comparison covered the ramp, not only uniform bricks
  RecordProperty("max_abs_diff", std::to_string(maxDiff));
}

TEST(SdfSampleGpu, EmptyBatch) {
  if (!cudaAvailable()) GTEST_SKIP() << "no CUDA device";
  Aabb box;
  box.extend(Vec3d(0, 0, 0));
  box.extend(Vec3d(1, 1, 1));
  const SdfGrid grid(GridSpec::covering(box, 0.5, 0.0), true);
  EXPECT_TRUE(sampleBatch(grid, {}, Backend::Cuda).empty());
  const auto one = sampleBatch(grid, {Vec3d(0.5, 0.5, 0.5)}, Backend::Cuda);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0], 255.0f);
}

}  // namespace
}  // namespace voxcam
