#include <gtest/gtest.h>

#include "core/errors.h"
#include "planner/linking.h"
#include "planner/machining_plane.h"
#include "planner/path_template.h"

using namespace voxcam;
using namespace voxcam::planner;

TEST(PathTemplate, IntervalFromScallopBall) {
  const Cutter c = Cutter::ball(6);
  const double h = 0.01;
  EXPECT_NEAR(intervalFromScallop(c, h), 2 * std::sqrt(2 * 3 * h - h * h), 1e-9);
  // Round trip: a ball stepping s leaves h = R − √(R² − (s/2)²).
  const double s = intervalFromScallop(c, 0.05);
  EXPECT_NEAR(3 - std::sqrt(9 - s * s / 4), 0.05, 1e-9);
  EXPECT_THROW(intervalFromScallop(c, 0), InputError);
}

TEST(PathTemplate, IntervalFromScallopBullUsesProfile) {
  const Cutter c = Cutter::bull(10, 1);
  const double s = intervalFromScallop(c, 0.02);
  // The torus leaves h at s/2 from the axis: heightAt(s/2) == h.
  EXPECT_NEAR(c.heightAt(s / 2), 0.02, 1e-6);
  EXPECT_NEAR(intervalFromOverlap(c, 0.25), 7.5, 1e-12);
}

TEST(PathTemplate, RasterCoversRegionAtAngle) {
  HeightMap m(Vec2d(0, 0), 0.1, 101, 51, 1.0f);
  const Region r = silhouetteRegion(m, 0);
  RasterOptions o;
  o.interval = 0.5;
  o.angleDeg = 30;
  o.pointStep = 0.05;
  const auto passes = rasterTemplate(r, o);
  ASSERT_FALSE(passes.empty());
  const Vec2d d(std::cos(degToRad(30)), std::sin(degToRad(30))), nrm(-d.y(), d.x());
  int rows = 0, last = -1;
  for (const auto& p : passes) {
    if (p.row != last) ++rows, last = p.row;
    for (const auto& q : p.pts) ASSERT_TRUE(r.contains(q.x(), q.y()));
    // Points of a pass lie on one row line: constant offset along the normal.
    for (const auto& q : p.pts) EXPECT_NEAR(q.dot(nrm), p.pts.front().dot(nrm), 1e-9);
    // Zigzag: odd rows run against d.
    if (p.pts.size() > 1) {
      EXPECT_EQ((p.pts[1] - p.pts[0]).dot(d) > 0, p.row % 2 == 0);
    }
  }
  // Offsets across the rectangle's projection on the normal, 0.5 apart.
  const double span = 10 * std::abs(nrm.x()) + 5 * std::abs(nrm.y());
  EXPECT_NEAR(rows, std::ceil(span / 0.5) + 1, 1.0);
}

TEST(PathTemplate, ClimbAndConventionalDirections) {
  HeightMap m(Vec2d(0, 0), 0.1, 41, 41, 1.0f);
  const Region r = silhouetteRegion(m, 0);
  RasterOptions o;
  o.interval = 1;
  o.milling = Milling::Climb;
  for (const auto& p : rasterTemplate(r, o)) EXPECT_GT(p.pts.back().x(), p.pts.front().x());
  o.milling = Milling::Conventional;
  for (const auto& p : rasterTemplate(r, o)) EXPECT_LT(p.pts.back().x(), p.pts.front().x());
}

TEST(PathTemplate, SilhouetteGrowsByRadius) {
  HeightMap m(Vec2d(0, 0), 0.1, 101, 101);
  m.at(50, 50) = 1.0f;
  const Region r = silhouetteRegion(m, 1.0);
  EXPECT_TRUE(r.contains(5.0 + 0.99, 5.0));
  EXPECT_FALSE(r.contains(5.0 + 1.11, 5.0));
  EXPECT_NEAR(double(r.count()), kPi * 100, 40);
}

// The region is the part's cells and every cell within `grow` of one (the disc test di² + dj² ≤
// (grow/spacing)², cell by cell), on a part with holes, islands, a notch at the map's edge and a
// radius that is not a whole number of cells: the span fill must match the definition exactly.
TEST(PathTemplate, SilhouetteEqualsTheCellByCellDisc) {
  const int nx = 97, ny = 83;
  HeightMap m(Vec2d(0, 0), 0.1, nx, ny);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const bool blob = (i - 40) * (i - 40) + (j - 30) * (j - 30) < 400;
      const bool hole = (i - 42) * (i - 42) + (j - 28) * (j - 28) < 25;
      const bool island = (i * 7 + j * 13) % 31 == 0 && i > 60;
      const bool edge = i < 3 && j > 50;
      if ((blob && !hole) || island || edge) m.at(i, j) = 1.0f;
    }
  for (const double grow : {0.0, 0.05, 0.37, 1.0, 2.55}) {
    const Region r = silhouetteRegion(m, grow);
    const double g = grow / m.spacing;
    const int gi = int(std::floor(g));
    size_t wrong = 0;
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        bool want = false;
        for (int dj = -gi; dj <= gi && !want; ++dj)
          for (int di = -gi; di <= gi && !want; ++di) {
            const int a = i + di, b = j + dj;
            want = a >= 0 && b >= 0 && a < nx && b < ny && !std::isnan(m.at(a, b)) &&
                   !(double(di) * di + double(dj) * dj > g * g);
          }
        wrong += (r.inside[size_t(i) + size_t(nx) * j] != 0) != want;
      }
    EXPECT_EQ(wrong, 0u) << "grow " << grow;
  }
}

TEST(MachiningPlane, ProjectsBoxAndBounds) {
  const Aabb box{Vec3d(1, 2, 3), Vec3d(5, 4, 6)};
  const MachiningPlane p = MachiningPlane::above(box, 2.0, 0.5);
  EXPECT_NEAR(p.p0.z(), 8.0, 1e-12);
  EXPECT_NEAR(p.p0.x(), 0.5, 1e-12);
  EXPECT_NEAR(p.p0.y(), 1.5, 1e-12);
  EXPECT_NEAR(p.umax, 5.0, 1e-12);
  EXPECT_NEAR(p.vmax, 3.0, 1e-12);
  // Inclined normal: eq. 4.1 projection lies on the plane, (s, t) reproduce it (eq. 4.2).
  const MachiningPlane q = MachiningPlane::above(box, 1.0, 0, Vec3d(1, 0, 1));
  const Vec3d x(3, 3, 4);
  EXPECT_NEAR(q.heightOf(q.project(x)), 0, 1e-12);
  const Vec2d st = q.param(x);
  EXPECT_NEAR((q.point(st.x(), st.y()) - q.project(x)).norm(), 0, 1e-12);
  for (int k = 0; k < 8; ++k) {
    const Vec3d c(k & 1 ? 5 : 1, k & 2 ? 4 : 2, k & 4 ? 6 : 3);
    const Vec2d s = q.param(c);
    EXPECT_GE(s.x(), -1e-9);
    EXPECT_GE(s.y(), -1e-9);
    EXPECT_LE(s.x(), q.umax + 1e-9);
    EXPECT_LE(s.y(), q.vmax + 1e-9);
    EXPECT_LT(q.heightOf(c), -1.0 + 1e-9);  // the plane clears every corner along n
  }
}

TEST(Linking, RemoveCollinearKeepsShape) {
  std::vector<Vec3d> pts;
  for (int k = 0; k <= 100; ++k) pts.emplace_back(0.1 * k, 0, k < 50 ? 0.0 : 0.1 * (k - 50));
  const size_t removed = removeCollinear(pts, 1e-6);
  EXPECT_EQ(removed, 98u);
  ASSERT_EQ(pts.size(), 3u);
  EXPECT_NEAR(pts[1].x(), 5.0, 1e-12);
  // A bump above the chord is never cut off (the chord would pass below it).
  std::vector<Vec3d> b = {Vec3d(0, 0, 0), Vec3d(1, 0, 0.0005), Vec3d(2, 0, 0)};
  EXPECT_EQ(removeCollinear(b, 0.001), 0u);
  std::vector<Vec3d> c = {Vec3d(0, 0, 0), Vec3d(1, 0, -0.0005), Vec3d(2, 0, 0)};
  EXPECT_EQ(removeCollinear(c, 0.001), 1u);
}

TEST(Linking, StaysDownOnlyWhenClear) {
  HeightMap m(Vec2d(0, 0), 0.1, 101, 101, 0.0f);
  for (int j = 0; j < 101; ++j) m.at(50, j) = 3.0f;  // a thin ridge at x = 5
  const Cutter c = Cutter::ball(2);
  const DropKernel k = makeDropKernel(c, 0.1, 2);
  const DropMap dm(m, k);
  DropRequest req;
  req.part = &dm;
  req.floorZ = 0;
  EXPECT_TRUE(straightMoveClear(req, Vec3d(1, 1, 0), Vec3d(1, 3, 0)));
  EXPECT_FALSE(straightMoveClear(req, Vec3d(2, 1, 0), Vec3d(8, 1, 0)));
  LinkOptions lo;
  lo.safeZ = 20;
  lo.maxStayDown = 100;
  const std::vector<std::vector<Vec3d>> passes = {{Vec3d(1, 1, 0), Vec3d(2, 1, 0)},
                                                  {Vec3d(2, 2, 0), Vec3d(1, 2, 0)},
                                                  {Vec3d(8, 2, 0), Vec3d(9, 2, 0)}};
  const auto pts = linkPasses(passes, req, nullptr, lo);
  int rapidsAtSafe = 0;
  for (const auto& p : pts)
    if (p.kind == gcode::PointKind::Rapid && p.p.z() == 20) ++rapidsAtSafe;
  // Entry (1), retract over the ridge + approach (2), final retract (1).
  EXPECT_EQ(rapidsAtSafe, 4);
  EXPECT_EQ(pts[3].kind, gcode::PointKind::Feed);  // pass 1 → 2 stays down
}
