// The B-spline surface: exact on ramps, close to the data on smooth reliefs, derivatives against
// finite differences, normal curvature of a sphere cap (section III.B).
#include "planner/relief/bspline_surface.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/errors.h"
#include "planner/relief/field_grid.h"

using namespace voxcam;
using namespace voxcam::relief;

namespace {

ReliefGrid grid(int cols, int rows, double W, double H,
                const std::function<double(double, double)>& f) {
  ReliefGrid g;
  g.cols = cols;
  g.rows = rows;
  g.width = W;
  g.height = H;
  g.dx = W / cols;
  g.dy = H / rows;
  g.z.resize(size_t(cols * rows));
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) g.at(c, r) = float(f(g.xOf(c), g.yOf(r)));
  return g;
}

}  // namespace

TEST(BSplineSurface, ReproducesAPlaneExactly) {
  auto f = [](double x, double y) { return -0.02 * x - 0.05 * y - 0.3; };
  const ReliefGrid g = grid(40, 30, 20, 15, f);
  for (int nu : {0, 10}) {
    const BSplineSurface s = BSplineSurface::fit(g, nu, nu ? 8 : 0);
    for (double x : {0.0, 3.3, 10.0, 19.9})
      for (double y : {0.0, 7.1, 15.0})
        EXPECT_NEAR(s.z(x, y), f(x, y), 1e-5) << nu << " " << x << "," << y;
    const auto d = s.derivatives(5, 5);
    EXPECT_NEAR(d.Su.z(), -0.02, 1e-5);
    EXPECT_NEAR(d.Sv.z(), -0.05, 1e-5);
    EXPECT_NEAR(d.Suu.z(), 0, 1e-4);
  }
}

TEST(BSplineSurface, SphereCapCurvatureAndDerivatives) {
  // z = √(R² − r²) − R over a 20 mm square, R = 30: normal curvature −1/R in every direction at the
  // top.
  const double R = 30;
  auto f = [&](double x, double y) {
    return std::sqrt(R * R - (x - 10) * (x - 10) - (y - 10) * (y - 10)) - R;
  };
  const ReliefGrid g = grid(80, 80, 20, 20, f);
  const BSplineSurface s = BSplineSurface::fit(g);
  EXPECT_NEAR(s.z(10, 10), 0, 1e-4);
  EXPECT_NEAR(s.z(4, 13), f(4, 13), 1e-4);
  EXPECT_NEAR(s.normalCurvature(10, 10, 1, 0), -1 / R, 0.02 / R);
  EXPECT_NEAR(s.normalCurvature(10, 10, 1, 1), -1 / R, 0.02 / R);
  // Off the top a sphere still has κ_n = −1/R in every direction.
  EXPECT_NEAR(s.normalCurvature(5, 14, 0.3, 1), -1 / R, 0.03 / R);
  // Derivatives against central differences of the spline itself.
  const double e = 1e-3;
  const auto d = s.derivatives(6.3, 12.1);
  EXPECT_NEAR(d.Su.z(), (s.z(6.3 + e, 12.1) - s.z(6.3 - e, 12.1)) / (2 * e), 1e-6);
  EXPECT_NEAR(d.Sv.z(), (s.z(6.3, 12.1 + e) - s.z(6.3, 12.1 - e)) / (2 * e), 1e-6);
  EXPECT_NEAR(d.Suv.z(),
              (s.z(6.3 + e, 12.1 + e) - s.z(6.3 + e, 12.1 - e) - s.z(6.3 - e, 12.1 + e) +
               s.z(6.3 - e, 12.1 - e)) /
                  (4 * e * e),
              1e-4);
  EXPECT_NEAR(d.Svv.z(), (s.z(6.3, 12.1 + e) - 2 * s.z(6.3, 12.1) + s.z(6.3, 12.1 - e)) / (e * e),
              1e-3);
  // The separable sampler agrees with point evaluation.
  const auto v = s.sample({0.5, 7.25, 19.0}, {2.0, 11.5});
  EXPECT_NEAR(v[4], s.z(7.25, 11.5), 1e-5);
  EXPECT_THROW(BSplineSurface::fit(g, 3, 10), UsageError);
}

TEST(FieldGrid, FlatAndCylinderLayouts) {
  auto f = [](double x, double y) { return -0.1 * x - 0.01 * y; };
  const ReliefGrid g = grid(50, 20, 10, 4, f);
  const BSplineSurface s = BSplineSurface::fit(g);
  const FieldGrid fl = flatField(s, 0.2, -10, 0);
  EXPECT_EQ(fl.nx, 51);
  EXPECT_NEAR(fl.xEnd(), 10, 1e-12);
  EXPECT_NEAR(fl.vEnd(), 4, 1e-12);
  EXPECT_NEAR(fl.sample(3.1, 2.2), f(3.1, 2.2), 1e-4);
  const FieldGrid cy = cylinderField(s, 0.2, false, -10, 0);
  EXPECT_NEAR(cy.sample(3.1, 1.0), f(3.1, 4 - 1.0), 1e-4);  // v is the arc from the top row
  const FieldGrid per = cylinderField(s, 0.2, true, -10, 0);
  EXPECT_EQ(per.nv, 20);
  EXPECT_NEAR(per.vEnd(), 4, 1e-12);
  // Clamping to the data range.
  const FieldGrid cl = flatField(s, 0.2, -0.5, 0);
  EXPECT_GE(cl.minZ(), -0.5f);
  // A height that is no whole number of steps: the samples still span [0, W] × [0, H] exactly
  // (pixel_footprint.h), the cells as near square as that allows.
  const BSplineSurface s2 = BSplineSurface::fit(grid(50, 21, 10, 4.13, f));
  const FieldGrid odd = flatField(s2, 0.2, -10, 0);
  EXPECT_EQ(odd.x0, 0);
  EXPECT_EQ(odd.v0, 0);
  EXPECT_NEAR(odd.xEnd(), 10, 1e-12);
  EXPECT_NEAR(odd.vEnd(), 4.13, 1e-12);
  EXPECT_NEAR(odd.sv, 4.13 / 21, 1e-12);
  EXPECT_NEAR(odd.sample(3.1, 4.13), f(3.1, 4.13), 2e-3);  // the top edge row
}
