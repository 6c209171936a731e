// CPU sampleBatch: the OpenMP loop equals SdfGrid::sample point by point, and the field is right.
#include "core/sdf_sample.h"

#include <gtest/gtest.h>

#include <random>

namespace voxcam {
namespace {

TEST(SdfSample, CpuBatchEqualsPointwiseSample) {
  Aabb box;
  box.extend(Vec3d(-5, -5, -5));
  box.extend(Vec3d(5, 5, 5));
  const GridSpec spec = GridSpec::covering(box, 0.25, 1.0);
  const SdfGrid grid = SdfGrid::fromSdf(spec, [](const Vec3d& p) { return p.norm() - 4.0; });
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-6, 6);
  std::vector<Vec3d> pts(20000);
  for (auto& p : pts) p = Vec3d(u(rng), u(rng), u(rng));
  const auto got = sampleBatch(grid, pts, Backend::Cpu);
  ASSERT_EQ(got.size(), pts.size());
  for (size_t i = 0; i < pts.size(); ++i) ASSERT_EQ(got[i], grid.sample(pts[i])) << i;
  // Inside far from the surface 255, outside far 0; on the surface 128 within a byte step or two.
  const auto fixed = sampleBatch(grid, {Vec3d(0, 0, 0), Vec3d(4.9, 4.9, 4.9), Vec3d(4, 0, 0)},
                                 Backend::Cpu);
  EXPECT_EQ(fixed[0], 255.0f);
  EXPECT_EQ(fixed[1], 0.0f);
  EXPECT_NEAR(fixed[2], 128.0f, 2.0f);
}

TEST(SdfSample, AutoOnSmallBatchUsesCpuAndEmptyIsEmpty) {
  Aabb box;
  box.extend(Vec3d(0, 0, 0));
  box.extend(Vec3d(1, 1, 1));
  const SdfGrid grid(GridSpec::covering(box, 0.5, 0.0), true);
  EXPECT_TRUE(sampleBatch(grid, {}).empty());
  const auto v = sampleBatch(grid, {Vec3d(0.5, 0.5, 0.5)});
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(v[0], 255.0f);
}

}  // namespace
}  // namespace voxcam
