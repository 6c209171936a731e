#include "core/height_map.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/errors.h"

namespace voxcam {
namespace {

TEST(HeightMap, BilinearIsExactOnAPlane) {
  const double a = 0.37, b = -1.21, c = 4.5;
  HeightMap h(Vec2d(-2.0, 1.5), 0.25, 33, 21);
  for (int j = 0; j < h.ny; ++j)
    for (int i = 0; i < h.nx; ++i) {
      const Vec2d p = h.position(i, j);
      h.at(i, j) = float(a * p.x() + b * p.y() + c);
    }
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> ux(-2.0, -2.0 + 32 * 0.25), uy(1.5, 1.5 + 20 * 0.25);
  for (int n = 0; n < 2000; ++n) {
    const double x = ux(rng), y = uy(rng);
    ASSERT_NEAR(h.sample(x, y), a * x + b * y + c, 1e-5);  // float storage
  }
  // The far corner and edges are inside.
  EXPECT_NEAR(h.sample(-2.0 + 32 * 0.25, 1.5 + 20 * 0.25), a * 6.0 + b * 6.5 + c, 1e-5);
  EXPECT_TRUE(std::isnan(h.sample(-2.01, 2.0)));
  EXPECT_TRUE(std::isnan(h.sample(0.0, 1.5 + 20 * 0.25 + 1e-6)));
  EXPECT_TRUE(std::isnan(h.sample(std::nan(""), 2.0)));
}

TEST(HeightMap, NaNNeighboursGiveNaN) {
  HeightMap h(Vec2d::Zero(), 1.0, 4, 4, 2.0f);
  h.at(1, 1) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_TRUE(std::isnan(h.sample(0.5, 0.5)));
  EXPECT_TRUE(std::isnan(h.sample(1.9, 1.9)));
  EXPECT_TRUE(std::isnan(h.sample(1.0, 1.0)));
  EXPECT_TRUE(std::isnan(h.sample(1.0, 0.5)));
  // Cells whose 2x2 stencil avoids (1, 1) are unaffected; a node reads its own value.
  EXPECT_FLOAT_EQ(float(h.sample(2.5, 2.5)), 2.0f);
  EXPECT_FLOAT_EQ(float(h.sample(2.0, 1.0)), 2.0f);
  EXPECT_FLOAT_EQ(float(h.sample(0.0, 2.0)), 2.0f);
  EXPECT_FLOAT_EQ(float(h.sample(2.0, 0.5)), 2.0f);
}

TEST(HeightMap, MinMaxIgnoreNaN) {
  HeightMap h(Vec2d::Zero(), 1.0, 3, 2);
  EXPECT_TRUE(std::isnan(h.maxValue()));
  EXPECT_TRUE(std::isnan(h.minValue()));
  h.at(0, 0) = 3.0f;
  h.at(2, 1) = -1.5f;
  h.at(1, 0) = 7.25f;
  EXPECT_EQ(h.maxValue(), 7.25f);
  EXPECT_EQ(h.minValue(), -1.5f);
  EXPECT_TRUE(h.contains(2.0, 1.0));
  EXPECT_FALSE(h.contains(2.0001, 1.0));
}

TEST(HeightMap, InvalidShapesAreErrors) {
  EXPECT_THROW(HeightMap(Vec2d::Zero(), 0.0, 3, 3), InputError);
  EXPECT_THROW(HeightMap(Vec2d::Zero(), 1.0, -1, 3), InputError);
  const HeightMap empty(Vec2d::Zero(), 1.0, 0, 0);
  EXPECT_TRUE(std::isnan(empty.sample(0, 0)));
}

}  // namespace
}  // namespace voxcam
