// Arc utility: sweep sense per plane (LinuxCNC ARC_FEED conventions), full turns, helix, segment
// count from the sagitta formula, chord error.
#include "gcode/arc.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/errors.h"

using namespace voxcam;
using namespace voxcam::gcode;

namespace {

Move arc(Plane p, bool cw, Vec4d from, Vec4d to, Vec3d c, int turns = 0) {
  Move m;
  m.kind = MoveKind::Arc;
  m.plane = p;
  m.cw = cw;
  m.from = from;
  m.to = to;
  m.center = c;
  m.turns = turns;
  return m;
}

}  // namespace

TEST(Arc, PlaneAxesAreRightHanded) {
  for (Plane p : {Plane::XY, Plane::ZX, Plane::YZ}) {
    const PlaneAxes a = planeAxes(p);
    Vec3d u = Vec3d::Zero(), v = Vec3d::Zero(), n = Vec3d::Zero();
    u[a.u] = 1;
    v[a.v] = 1;
    n[a.n] = 1;
    EXPECT_NEAR((u.cross(v) - n).norm(), 0, 1e-15);
  }
  EXPECT_EQ(planeAxes(Plane::ZX).u, 2);  // LinuxCNC prints Z first for XZ
  EXPECT_EQ(planeAxes(Plane::ZX).v, 0);
}

TEST(Arc, QuarterSweepSignsXY) {
  // (10,0) -> (0,10) about the origin: ccw a quarter, cw three quarters.
  const Move ccw = arc(Plane::XY, false, {10, 0, 0, 0}, {0, 10, 0, 0}, {0, 0, 0});
  const Move cw = arc(Plane::XY, true, {10, 0, 0, 0}, {0, 10, 0, 0}, {0, 0, 0});
  EXPECT_NEAR(arcSweep(ccw), kPi / 2, 1e-12);
  EXPECT_NEAR(arcSweep(cw), -1.5 * kPi, 1e-12);
  EXPECT_NEAR(arcLength(ccw), 5 * kPi, 1e-12);
  EXPECT_NEAR(arcRadius(ccw), 10, 1e-12);
}

TEST(Arc, G18SenseMatchesLinuxCnc) {
  // rs274_canon.py header: from the origin "G18 G2 X10 Z0 I5 K0" prints rotation −1, a cw half
  // circle about +Y (G2 is clockwise seen from +Y). Rotating −90° about +Y maps the start's
  // offset from the centre, −X, onto −Z: the arc passes through Z = −5.
  const Move m = arc(Plane::ZX, true, {0, 0, 0, 0}, {10, 0, 0, 0}, {5, 0, 0});
  EXPECT_NEAR(arcSweep(m), -kPi, 1e-12);
  const Vec4d mid = arcPointAt(m, 0.5);
  const Eigen::AngleAxisd rot(-kPi / 2, Vec3d::UnitY());
  const Vec3d r = rot * Vec3d(-5, 0, 0);
  EXPECT_NEAR(r.z(), -5, 1e-12);
  EXPECT_NEAR(mid[0], 5, 1e-12);
  EXPECT_NEAR(mid[2], -5, 1e-12);
  EXPECT_NEAR(mid[1], 0, 1e-12);
}

TEST(Arc, G19SenseMatchesLinuxCnc) {
  // "G19 G3 Y10 Z0 J5 K0" from (10,0,0) prints rotation +1: ccw about +X. The start's offset
  // (Y, Z) = (−5, 0) turned +90° becomes (0, −5): the arc passes through Z = −5.
  const Move m = arc(Plane::YZ, false, {10, 0, 0, 0}, {10, 10, 0, 0}, {10, 5, 0});
  EXPECT_NEAR(arcSweep(m), kPi, 1e-12);
  const Vec4d mid = arcPointAt(m, 0.5);
  EXPECT_NEAR(mid[1], 5, 1e-12);
  EXPECT_NEAR(mid[2], -5, 1e-12);
  const Eigen::AngleAxisd rot(kPi / 2, Vec3d::UnitX());
  EXPECT_NEAR((rot * Vec3d(0, -5, 0)).z(), -5, 1e-12);
  EXPECT_NEAR(mid[0], 10, 1e-12);
}

TEST(Arc, FullCircleAndTurns) {
  const Move full = arc(Plane::XY, false, {10, 0, 0, 0}, {10, 0, 0, 0}, {0, 0, 0});
  EXPECT_NEAR(arcSweep(full), 2 * kPi, 1e-12);
  const Move two = arc(Plane::XY, true, {10, 0, 0, 0}, {10, 0, -4, 0}, {0, 0, 0}, 1);
  EXPECT_NEAR(arcSweep(two), -4 * kPi, 1e-12);
  EXPECT_NEAR(arcLength(two), std::hypot(40 * kPi, 4.0), 1e-9);
}

TEST(Arc, HelixInterpolatesNormalAxisAndA) {
  const Move m = arc(Plane::XY, false, {10, 0, 0, 0}, {-10, 0, -2, 90}, {0, 0, 0});
  const auto pts = linearizeArc(m, 0.001);
  ASSERT_GT(pts.size(), 10u);
  for (size_t i = 0; i < pts.size(); ++i) {
    const Vec4d& p = pts[i];
    const double th = std::atan2(p[1], p[0]);
    const double t = th / kPi;  // 0..1 over the half turn
    EXPECT_NEAR(std::hypot(p[0], p[1]), 10, 1e-12);
    EXPECT_NEAR(p[2], -2 * t, 1e-9);
    EXPECT_NEAR(p[3], 90 * t, 1e-9);
  }
  EXPECT_EQ(pts.back(), m.to);
}

TEST(Arc, SegmentCountFromSagitta) {
  const double r = 10, tol = 0.01;
  const Move full = arc(Plane::XY, false, {r, 0, 0, 0}, {r, 0, 0, 0}, {0, 0, 0});
  const int n = arcSegmentCount(full, tol);
  EXPECT_EQ(n, static_cast<int>(std::ceil(2 * kPi / (2 * std::acos(1 - tol / r)))));
  const auto pts = linearizeArc(full, tol);
  ASSERT_EQ(static_cast<int>(pts.size()), n);
  // Every chord's midpoint within tol of the circle, and not far inside it (tight bound).
  Vec4d prev = full.from;
  double worst = 0;
  for (const Vec4d& p : pts) {
    const Vec2d mid = 0.5 * (prev.head<2>() + p.head<2>());
    worst = std::max(worst, r - mid.norm());
    prev = p;
  }
  EXPECT_LE(worst, tol);
  EXPECT_GT(worst, 0.5 * tol);
  // A huge tolerance still gives at least 3 segments per turn.
  EXPECT_EQ(arcSegmentCount(full, 100.0), 3);
  EXPECT_THROW(arcSegmentCount(full, 0.0), UsageError);
}

TEST(Arc, RadiusMismatchBlendsToEnd) {
  // End radius 10.001 vs start 10: the last point is exactly `to`, mid radius halfway.
  const Move m = arc(Plane::XY, false, {10, 0, 0, 0}, {-10.001, 0, 0, 0}, {0, 0, 0});
  const Vec4d mid = arcPointAt(m, 0.5);
  EXPECT_NEAR(mid.head<2>().norm(), 10.0005, 1e-12);
  EXPECT_EQ(linearizeArc(m, 0.01).back(), m.to);
}
