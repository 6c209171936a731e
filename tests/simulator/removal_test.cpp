// Material removal against analytic truths: dimple, slots, ring groove, helix, 4-axis groove,
// removed volume, attribution, findings and the unknown start. On the CPU backend here; the same
// cases run on CUDA from removal_analytic_gpu_test.cpp (which defines VOXCAM_REMOVAL_TEST_CUDA
// and includes this file), so every analytic check holds on both backends.
#include <gtest/gtest.h>

#include "tests/common/device.h"

#include <cmath>
#include <random>
#if defined(VOXCAM_HAVE_OPENMP)
#include <omp.h>
#endif

#include "core/cutter.h"
#include "core/errors.h"
#include "core/parallel.h"
#include "gcode/move.h"
#include "simulator/simulation.h"
#include "simulator/stock.h"

namespace voxcam::simulator {
namespace {

using gcode::Move;
using gcode::MoveKind;
using gcode::MoveList;

#if defined(VOXCAM_REMOVAL_TEST_CUDA)
constexpr Backend kBackend = Backend::Cuda;
#define VOXCAM_REMOVAL_SUITE RemovalCuda
#else
constexpr Backend kBackend = Backend::Cpu;
#define VOXCAM_REMOVAL_SUITE Removal
#endif

// The suite's fixture: on CUDA every case skips without a device.
class VOXCAM_REMOVAL_SUITE : public ::testing::Test {
 protected:
  void SetUp() override {
    if (kBackend == Backend::Cuda) VOXCAM_SKIP_WITHOUT_CUDA();
  }
};

Move line(MoveKind kind, Vec4d from, Vec4d to, int lineNo) {
  Move m;
  m.kind = kind;
  m.from = from;
  m.to = to;
  m.line = lineNo;
  m.feed = kind == MoveKind::Rapid ? 0 : 600;
  m.tool = 1;
  return m;
}
Move feed(Vec3d a, Vec3d b, int lineNo = 0) {
  return line(MoveKind::Feed, Vec4d(a.x(), a.y(), a.z(), 0), Vec4d(b.x(), b.y(), b.z(), 0), lineNo);
}

Aabb box(Vec3d lo, Vec3d hi) {
  Aabb b;
  b.extend(lo);
  b.extend(hi);
  return b;
}

// Height of the cut surface under (x, y), by a downward raycast from z0.
double surfaceZ(const Stock& s, double x, double y, double z0 = 2.0) {
  const auto t = s.raycast(Vec3d(x, y, z0), Vec3d(0, 0, -1), 20.0, 1e-6);
  EXPECT_TRUE(t.has_value());
  return t ? z0 - *t : 1e9;
}

struct CutResult {
  double removed = 0;
  std::vector<Finding> findings;
};

CutResult cut(Stock& s, const Cutter& c, const MoveList& moves) {
  const double before = s.insideVolume();
  SimulationOptions o;
  o.backend = kBackend;
  Simulation sim(s, {{1, c}}, o);
  sim.run(moves);
  sim.finish();
  return {before - s.insideVolume(), sim.findings()};
}

TEST_F(VOXCAM_REMOVAL_SUITE, BallPlungeLeavesASphericalDimple) {
  const double v = 0.05, R = 2.0;
  Stock s = Stock::box(box({0, 0, -4}, {10, 10, 0}), v);
  const CutResult r = cut(s, Cutter::ball(2 * R), {feed({5.013, 5.027, 5}, {5.013, 5.027, -1})});
  // Tip at z = -1: sphere of radius R centred 1 mm above the top.
  for (double rr : {0.0, 0.3, 0.7, 1.0, 1.3}) {
    const double expect = 1.0 - std::sqrt(R * R - rr * rr);
    EXPECT_NEAR(surfaceZ(s, 5.013 + rr, 5.027), expect, 0.03 * v) << "r " << rr;
    EXPECT_NEAR(surfaceZ(s, 5.013, 5.027 - rr), expect, 0.03 * v) << "r " << rr;
  }
  // Rim radius sqrt(R² - 1): just outside it the top is untouched.
  EXPECT_NEAR(surfaceZ(s, 5.013 + std::sqrt(3.0) + 0.2, 5.027), 0.0, 0.03 * v);
  const double cap = kPi * 1.0 * (3 * R - 1.0) / 3;  // cap of height 1
  EXPECT_NEAR(r.removed, cap, 0.01 * cap);
  EXPECT_TRUE(r.findings.empty());
}

TEST_F(VOXCAM_REMOVAL_SUITE, FlatSlotHasWidthDepthAndAFlatFloor) {
  const double v = 0.05;
  Stock s = Stock::box(box({0, 0, -3}, {12, 10, 0}), v);
  const CutResult r = cut(s, Cutter::flat(4), {feed({3, 5.01, -1.2}, {9, 5.01, -1.2}, 12)});
  for (double x : {3.5, 5.0, 6.3, 8.5})
    for (double y : {3.6, 4.4, 5.0, 5.9, 6.5}) EXPECT_NEAR(surfaceZ(s, x, y), -1.2, 0.03 * v);
  // Walls at y = 5.01 ± 2.
  for (double x : {4.0, 6.0, 8.0}) {
    const auto hi = s.raycast(Vec3d(x, 5.01, -0.6), Vec3d(0, 1, 0), 5);
    const auto lo = s.raycast(Vec3d(x, 5.01, -0.6), Vec3d(0, -1, 0), 5);
    ASSERT_TRUE(hi && lo);
    EXPECT_NEAR(*hi, 2.0, 0.03 * v);
    EXPECT_NEAR(*lo, 2.0, 0.03 * v);
  }
  const double slot = (6 * 4 + kPi * 4) * 1.2;
  EXPECT_NEAR(r.removed, slot, 0.01 * slot);
}

TEST_F(VOXCAM_REMOVAL_SUITE, BullNoseSlotHasTheCornerRadius) {
  const double v = 0.05, D = 6, rc = 1;
  Stock s = Stock::box(box({0, 0, -3}, {14, 10, 0}), v);
  const double y0 = 5.003, depth = 1.5;
  const CutResult r = cut(s, Cutter::bull(D, rc), {feed({4, y0, -depth}, {10, y0, -depth})});
  const double flat = D / 2 - rc;  // flat part of the bottom
  for (double dy : {0.0, 1.0, 1.9}) EXPECT_NEAR(surfaceZ(s, 7, y0 + dy), -depth, 0.03 * v);
  for (double deg : {20.0, 40.0, 60.0}) {
    const double phi = degToRad(deg);
    const double dy = flat + rc * std::sin(phi), z = -depth + rc * (1 - std::cos(phi));
    EXPECT_NEAR(surfaceZ(s, 7, y0 + dy), z, 0.03 * v) << deg;
    EXPECT_NEAR(surfaceZ(s, 7, y0 - dy), z, 0.03 * v) << deg;
  }
  // Volume: cross-section (flat bottom + two quarter-circle corners + walls) × length + two
  // half-revolution end caps (Pappus on the half section, centroid from the axis).
  const double h = depth;
  const double corner = rc * rc * (1 - kPi / 4);     // material left in each corner square
  const double section = D * h - 2 * corner;         // full rectangle minus corners
  // Half section (one side of the axis): area A/2, centroid distance from the axis xc.
  const double halfA = section / 2;
  const double rect = (D / 2) * h;
  const double xRect = D / 4;
  const double xCorner = (D / 2) - rc * (10 - 3 * kPi) / (12 - 3 * kPi);
  const double xc = (rect * xRect - corner * xCorner) / halfA;
  const double caps = 2 * kPi * xc * halfA;  // two half revolutions = one full
  const double vol = section * 6 + caps;
  EXPECT_NEAR(r.removed, vol, 0.01 * vol);
}

TEST_F(VOXCAM_REMOVAL_SUITE, BallRampFollowsTheCapsule) {
  // A general 3D direction (golden-section path): the groove bottom under the centre line lies
  // R / cos(alpha) below the ball centre.
  const double v = 0.05, R = 1.5;
  Stock s = Stock::box(box({0, 0, -3}, {12, 10, 0}), v);
  const Vec3d a(2, 5.02, 0.5), b(10, 5.02, -1.5);
  cut(s, Cutter::ball(2 * R), {feed(a, b)});
  const double slope = (b.z() - a.z()) / (b.x() - a.x());
  const double cosA = 1 / std::sqrt(1 + slope * slope);
  for (double x : {5.0, 6.5, 8.0, 9.5}) {
    const double centre = a.z() + R + slope * (x - a.x());
    EXPECT_NEAR(surfaceZ(s, x, 5.02), centre - R / cosA, 0.03 * v) << x;
  }
}

Move arc(Vec3d from, Vec3d to, Vec3d centre, bool cw, int lineNo = 0) {
  Move m = line(MoveKind::Arc, Vec4d(from.x(), from.y(), from.z(), 0),
                Vec4d(to.x(), to.y(), to.z(), 0), lineNo);
  m.center = centre;
  m.cw = cw;
  return m;
}

TEST_F(VOXCAM_REMOVAL_SUITE, FullCircleG2RingGroove) {
  const double v = 0.05, R = 1.0, rho = 3.0, depth = 0.5;
  Stock s = Stock::box(box({0, 0, -2}, {10, 10, 0}), v);
  const Vec3d c(5.01, 4.98, -depth);
  const Vec3d start = c + Vec3d(rho, 0, 0);
  const CutResult r = cut(s, Cutter::ball(2 * R), {arc(start, start, c, true)});
  for (double deg = 7; deg < 360; deg += 37) {
    const double t = degToRad(deg);
    EXPECT_NEAR(surfaceZ(s, c.x() + rho * std::cos(t), c.y() + rho * std::sin(t)), -depth,
                0.03 * v) << deg;
    // Half a tool radius off the centre line: on the ball.
    const double off = 0.5;
    EXPECT_NEAR(surfaceZ(s, c.x() + (rho + off) * std::cos(t), c.y() + (rho + off) * std::sin(t)),
                -depth + R - std::sqrt(R * R - off * off), 0.03 * v) << deg;
  }
  // Pappus: circular segment of height `depth` of the ball section, centroid on radius rho.
  const double seg = R * R * std::acos((R - depth) / R) - (R - depth) * std::sqrt(2 * R * depth - depth * depth);
  const double vol = seg * 2 * kPi * rho;
  EXPECT_NEAR(r.removed, vol, 0.01 * vol);
}

// Flat end mill of radius rt on a half-turn cw helix of radius rho descending from z = 0 to -h:
// at plan point p the floor lies at -h·t_last(p), t_last the last time the tool covered p.
double helixFloorT(double px, double py, double rho, double rt) {
  const double r = std::hypot(px, py);
  if (r < 1e-12) return -1;
  const double c = (r * r + rho * rho - rt * rt) / (2 * r * rho);
  if (c > 1) return -1;
  const double beta = c < -1 ? kPi : std::acos(c);
  // Path angle theta(t) = -pi t (cw from +X); covered while |theta - thetaP| <= beta.
  double best = -1;
  const double thetaP = std::atan2(py, px);
  for (int k = -1; k <= 1; ++k) {
    const double lo = thetaP + 2 * kPi * k - beta, hi = thetaP + 2 * kPi * k + beta;
    // t in [0,1] with theta = -pi t in [lo, hi] -> t in [-hi/pi, -lo/pi]
    const double t0 = std::max(0.0, -hi / kPi), t1 = std::min(1.0, -lo / kPi);
    if (t0 <= t1) best = std::max(best, t1);
  }
  return best;
}

TEST_F(VOXCAM_REMOVAL_SUITE, HelixFloorAndVolume) {
  const double v = 0.05, rt = 1.0, rho = 3.0, h = 1.0;
  Stock s = Stock::box(box({0, 0, -2}, {10, 10, 0}), v);
  const Vec3d c(5.003, 5.007, 0);
  const CutResult r =
      cut(s, Cutter::flat(2 * rt),
          {arc(c + Vec3d(rho, 0, 0), c + Vec3d(-rho, 0, -h), Vec3d(c.x(), c.y(), 0), true)});
  for (double deg : {-40.0, -75.0, -110.0, -150.0}) {
    const double t = degToRad(deg);
    for (double off : {-0.5, 0.0, 0.5}) {
      const double px = (rho + off) * std::cos(t), py = (rho + off) * std::sin(t);
      const double tl = helixFloorT(px, py, rho, rt);
      ASSERT_GE(tl, 0);
      // The floor here is the envelope of the bottom rim's helical motion (no crease-free
      // plane): trilinear sampling is measured at up to 0.031 voxel, so 0.05 voxel.
      EXPECT_NEAR(surfaceZ(s, c.x() + px, c.y() + py), -h * tl, 0.05 * v) << deg << " " << off;
    }
  }
  // Volume: integrate the floor depth over the plan on a fine grid.
  double vol = 0;
  const double step = 0.004;
  for (double x = -rho - rt; x <= rho + rt; x += step)
    for (double y = -rho - rt; y <= rho + rt; y += step) {
      const double tl = helixFloorT(x + step / 2, y + step / 2, rho, rt);
      if (tl > 0) vol += h * tl * step * step;
    }
  EXPECT_NEAR(r.removed, vol, 0.01 * vol);
}

TEST_F(VOXCAM_REMOVAL_SUITE, FourAxisGrooveAllRound) {
  const double v = 0.1, Rb = 10, R = 2, depth = 1;
  Stock s = Stock::cylinderX(0, 20, Rb, v);
  const double zTip = Rb - depth, x = 10.02;
  MoveList moves = {line(MoveKind::Rapid, Vec4d(x, 0, 15, 0), Vec4d(x, 0, zTip + 3, 0), 1),
                    line(MoveKind::Feed, Vec4d(x, 0, zTip + 3, 0), Vec4d(x, 0, zTip, 0), 2),
                    line(MoveKind::Feed, Vec4d(x, 0, zTip, 0), Vec4d(x, 0, zTip, 360), 3)};
  const double before = s.insideVolume();
  SimulationOptions o;
  o.backend = kBackend;
  Simulation sim(s, {{1, Cutter::ball(2 * R)}}, o);
  sim.run(moves);
  sim.finish();
  EXPECT_TRUE(sim.findings().empty());
  for (double deg = 3; deg < 360; deg += 23) {
    const double t = degToRad(deg);
    const Vec3d dir(0, -std::sin(t), -std::cos(t));  // inwards
    const Vec3d o3 = Vec3d(x, 0, 0) - 12.0 * dir;
    const auto hit = s.raycast(o3, dir, 6.0, 1e-6);
    ASSERT_TRUE(hit);
    EXPECT_NEAR(12.0 - *hit, zTip, 0.05 * v) << deg;
  }
  // Ball section (radius R, centre at radius zTip + R) below radius Rb, revolved (Pappus).
  const double d = zTip + R - Rb;  // centre above the surface
  const double alpha = std::acos(d / R);
  const double area = R * R * (alpha - std::sin(alpha) * std::cos(alpha));
  const double cen = 4 * R * std::pow(std::sin(alpha), 3) / (3 * (2 * alpha - std::sin(2 * alpha)));
  const double vol = area * 2 * kPi * (zTip + R - cen);
  EXPECT_NEAR(before - s.insideVolume(), vol, 0.01 * vol);
}

// B (about Y, SimulationOptions::rotaryAxis 1): the workpiece point under the machine tip p at
// angle B is R_y(B)·p, the tool's axis R_y(B)·ẑ (rotary_table.h).
Move turnB(Move m, double b0, double b1) {
  m.fromBC = Vec2d(b0, 0);
  m.toBC = Vec2d(b1, 0);
  return m;
}

TEST_F(VOXCAM_REMOVAL_SUITE, BAxisGrooveFollowsTheTurnAboutY) {
  // A 4 mm ball with its tip 9 mm above the Y axis while B turns 0 → 90°: a groove whose floor
  // is the circle of radius 9 about Y in the +X, +Z quadrant of a 20 mm cube, and none outside it.
  const double v = 0.1, R = 2, zTip = 9;
  Stock s = Stock::box(box({-10, -10, -10}, {10, 10, 10}), v);
  MoveList moves = {
      line(MoveKind::Rapid, Vec4d(0, 0, 15, 0), Vec4d(0, 0, zTip + 3, 0), 1),
      line(MoveKind::Feed, Vec4d(0, 0, zTip + 3, 0), Vec4d(0, 0, zTip, 0), 2),
      turnB(line(MoveKind::Feed, Vec4d(0, 0, zTip, 0), Vec4d(0, 0, zTip, 0), 3), 0, 90)};
  SimulationOptions o;
  o.backend = kBackend;
  o.rotaryAxis = 1;
  Simulation sim(s, {{1, Cutter::ball(2 * R)}}, o);
  sim.run(moves);
  sim.finish();
  EXPECT_TRUE(sim.findings().empty());
  auto depth = [&](double deg, double y) {  // 12 − the first material along the inward ray
    const double t = degToRad(deg);
    const Vec3d dir(-std::sin(t), 0, -std::cos(t));
    const auto hit = s.raycast(Vec3d(0, y, 0) - 12.0 * dir, dir, 8.0, 1e-6);
    return hit ? 12.0 - *hit : -1.0;
  };
  for (double deg : {8.0, 30.0, 45.0, 60.0, 82.0})
    EXPECT_NEAR(depth(deg, 0), zTip, 0.05 * v) << deg;
  // Outside the turned range the cube's own face: z = 10 (−20°) and x = 10 (110°).
  EXPECT_NEAR(depth(-20, 0), 10 / std::cos(degToRad(20)), 0.05 * v);
  EXPECT_NEAR(depth(110, 0), 10 / std::cos(degToRad(20)), 0.05 * v);
  // Across the groove at 45°: the ball's section, radius 9 + R − √(R² − y²) about Y.
  for (double y : {0.5, 1.0, 1.5})
    EXPECT_NEAR(depth(45, y), zTip + R - std::sqrt(R * R - y * y), 0.05 * v) << y;
  const Vec3d at45(std::sqrt(50.0), 0, std::sqrt(50.0));  // radius 10 at 45°
  EXPECT_FALSE(s.inside(at45 + Vec3d(0, 1.5, 0)));
  EXPECT_TRUE(s.inside(at45 + Vec3d(0, 2.3, 0)));  // beyond the groove's half width R
}

TEST_F(VOXCAM_REMOVAL_SUITE, BAxisIndexedPlungeAndSlotEnterThePlusXFace) {
  // At B = 90 the tool points along −X into the cube's +X face (its axis R_y(90°)·ẑ = +X): a
  // plunge of the tip to machine Z 8 makes a flat-bottomed 4 mm hole with its floor at X 8, and
  // a machine-Y feed slots along Y there.
  const double v = 0.05;
  Stock s = Stock::box(box({-2, -6, -4}, {10, 6, 4}), v);
  MoveList moves = {
      turnB(line(MoveKind::Rapid, Vec4d(0, 0, 15, 0), Vec4d(0, -3, 12, 0), 1), 90, 90),
      turnB(line(MoveKind::Feed, Vec4d(0, -3, 12, 0), Vec4d(0, -3, 8, 0), 2), 90, 90),
      turnB(line(MoveKind::Feed, Vec4d(0, -3, 8, 0), Vec4d(0, 3, 8, 0), 3), 90, 90)};
  const double before = s.insideVolume();
  SimulationOptions o;
  o.backend = kBackend;
  o.rotaryAxis = 1;
  Simulation sim(s, {{1, Cutter::flat(4)}}, o);
  sim.run(moves);
  sim.finish();
  for (double y : {-3.0, 0.0, 2.5})
    for (double z : {-1.5, 0.0, 1.5}) {
      const auto floor = s.raycast(Vec3d(12, y, z), Vec3d(-1, 0, 0), 6.0, 1e-6);
      ASSERT_TRUE(floor);
      EXPECT_NEAR(12 - *floor, 8.0, 0.05 * v) << y << " " << z;
    }
  // The slot's walls at Z ±2 (machine X ∓2), from its middle outwards.
  for (double sgn : {-1.0, 1.0}) {
    const auto wall = s.raycast(Vec3d(9, 0, 0), Vec3d(0, 0, sgn), 4.0, 1e-6);
    ASSERT_TRUE(wall);
    EXPECT_NEAR(*wall, 2.0, 0.05 * v);
  }
  EXPECT_TRUE(s.inside(Vec3d(9, 0, 2.3)));
  EXPECT_TRUE(s.inside(Vec3d(7.7, 0, 0)));
  // The removed volume: a 2 mm deep slot, 4 mm wide and 6 mm long with semicircular ends.
  const double vol = 2 * (4 * 6 + kPi * 4);
  EXPECT_NEAR(before - s.insideVolume(), vol, 0.01 * vol);
}

TEST_F(VOXCAM_REMOVAL_SUITE, ARotaryAxisMoveIsRefusedWhenTheSimulationTurnsB) {
  Stock s = Stock::box(box({0, 0, -1}, {4, 4, 0}), 0.1);
  SimulationOptions o;
  o.backend = kBackend;
  Simulation sim(s, {{1, Cutter::flat(2)}}, o);  // rotaryAxis 0: A
  try {
    sim.run({turnB(line(MoveKind::Feed, Vec4d(2, 2, 1, 0), Vec4d(2, 2, 1, 0), 7), 0, 30)});
    FAIL() << "a B move on an A simulation was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.location().line, 7);
    EXPECT_NE(std::string(e.what()).find("turns B"), std::string::npos) << e.what();
  }
}

TEST_F(VOXCAM_REMOVAL_SUITE, SlotFloorNamesTheLineThatCutIt) {
  const double v = 0.05;
  Stock s = Stock::box(box({0, 0, -3}, {12, 10, 0}), v);
  SimulationOptions o;
  o.backend = kBackend;
  Simulation sim(s, {{1, Cutter::flat(4)}}, o);
  sim.run({line(MoveKind::Rapid, Vec4d(2, 5, 5, 0), Vec4d(2, 5, 1, 0), 10),
           line(MoveKind::Feed, Vec4d(2, 5, 1, 0), Vec4d(2, 5, -1, 0), 11),
           line(MoveKind::Feed, Vec4d(2, 5, -1, 0), Vec4d(10, 5, -1, 0), 12),
           line(MoveKind::Feed, Vec4d(10, 5, -1, 0), Vec4d(10, 5, 1, 0), 13)});
  sim.finish();
  // Voxels of the floor (just under z = -1, where the byte ramp lies) between the plunges.
  int named = 0;
  for (double x = 4.5; x <= 7.5; x += 0.5)
    for (double y = 4; y <= 6; y += 0.5) {
      const Vec3i ijk = ((Vec3d(x, y, -1 - 0.5 * v) - s.spec().origin) / v)
                            .array().round().cast<int>();
      const uint32_t m = s.moveAt(ijk.x(), ijk.y(), ijk.z());
      ASSERT_NE(m, kNoMove);
      EXPECT_EQ(sim.moves()[m].line, 12);
      ++named;
      const auto near = s.movesNear(Vec3d(x, y, -1), 2 * v);
      ASSERT_EQ(near.size(), 1u);
      EXPECT_EQ(sim.moves()[near[0]].line, 12);
    }
  EXPECT_GT(named, 20);
  // The plunge's floor keeps the plunge's line where the slot did not pass again... the slot
  // starts there, so it re-cuts nothing lower: the wall behind the plunge at x = 2 - 2 is line 11.
  const auto nearPlunge = s.movesNear(Vec3d(0.05, 5, -0.5), 2 * v);
  ASSERT_FALSE(nearPlunge.empty());
  EXPECT_EQ(sim.moves()[nearPlunge[0]].line, 11);
}

TEST_F(VOXCAM_REMOVAL_SUITE, RapidThroughStockIsReportedWithItsLine) {
  const double v = 0.1;
  Stock s = Stock::box(box({0, 0, -3}, {12, 10, 0}), v);
  const CutResult r =
      cut(s, Cutter::ball(3),
          {line(MoveKind::Rapid, Vec4d(-3, 5, 5, 0), Vec4d(-3, 5, -0.5, 0), 20),
           line(MoveKind::Rapid, Vec4d(-3, 5, -0.5, 0), Vec4d(15, 5, -0.5, 0), 21),
           line(MoveKind::Rapid, Vec4d(15, 5, -0.5, 0), Vec4d(15, 5, 5, 0), 22)});
  ASSERT_EQ(r.findings.size(), 1u);
  EXPECT_EQ(r.findings[0].kind, "rapid_in_stock");
  EXPECT_EQ(r.findings[0].line, 21);
  EXPECT_GT(r.removed, 5.0);
}

TEST_F(VOXCAM_REMOVAL_SUITE, ShankTouchingStockIsReported) {
  const double v = 0.1;
  auto blank = [&] { return Stock::box(box({0, 0, -5}, {12, 10, 0}), v); };
  // A shank as wide as the flutes follows them down a plunge without touching material, but it
  // rubs when the slot moves sideways with the flutes buried deeper than their length.
  {
    Stock s = blank();
    Cutter c = Cutter::flat(4);
    c.setFluteLength(2);
    c.setShank(2, 40);
    const CutResult r =
        cut(s, c, {feed({2, 5, 3}, {2, 5, -3}, 30), feed({2, 5, -3}, {10, 5, -3}, 31)});
    ASSERT_EQ(r.findings.size(), 1u);
    EXPECT_EQ(r.findings[0].kind, "shank_contact");
    EXPECT_EQ(r.findings[0].line, 31);
  }
  // A wider shank already touches on the plunge.
  {
    Stock s = blank();
    Cutter c = Cutter::flat(4);
    c.setFluteLength(2);
    c.setShank(3, 40);
    const CutResult r = cut(s, c, {feed({2, 5, 3}, {2, 5, -3}, 30)});
    ASSERT_EQ(r.findings.size(), 1u);
    EXPECT_EQ(r.findings[0].kind, "shank_contact");
    EXPECT_EQ(r.findings[0].line, 30);
  }
  // Long enough flutes: no finding.
  {
    Stock s = blank();
    Cutter c = Cutter::flat(4);
    c.setFluteLength(4);
    EXPECT_TRUE(cut(s, c, {feed({2, 5, 3}, {2, 5, -3}, 30), feed({2, 5, -3}, {10, 5, -3}, 31)})
                    .findings.empty());
  }
}

TEST_F(VOXCAM_REMOVAL_SUITE, FirstMoveFromTheUnknownStartCutsNothing) {
  const double v = 0.1;
  Stock s = Stock::box(box({0, 0, -3}, {12, 10, 0}), v);
  Move first = line(MoveKind::Rapid, Vec4d(0, 0, 0, 0), Vec4d(6, 5, 5, 0), 1);
  first.fromUnknown = true;
  const CutResult r = cut(s, Cutter::flat(6), {first, feed({6, 5, 5}, {6, 5, 1}, 2)});
  EXPECT_NEAR(r.removed, 0.0, 1e-9);
  EXPECT_TRUE(r.findings.empty());
}

TEST_F(VOXCAM_REMOVAL_SUITE, SameVoxelsAndAttributionForAnyThreadCountAndBatch) {
#if defined(VOXCAM_HAVE_OPENMP)
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ux(1, 11), uy(1, 9), uz(-2.5, 0.5);
  MoveList moves;
  Vec3d p(6, 5, 2);
  for (int i = 0; i < 60; ++i) {
    const Vec3d q(ux(rng), uy(rng), uz(rng));
    moves.push_back(feed(p, q, i + 1));
    p = q;
  }
  Aabb b = box({0, 0, -3}, {12, 10, 0});
  const Stock blank = Stock::box(b, 0.1);
  Stock one = blank, two = blank;
  const int saved = omp_get_max_threads();
  for (auto [s, threads, batch] : {std::tuple{&one, 1, size_t(8192)}, std::tuple{&two, 2, size_t(7)}}) {
    omp_set_num_threads(threads);
    SimulationOptions o;
    o.backend = kBackend;
    o.batchPrimitives = batch;
    Simulation sim(*s, {{1, Cutter::bull(3, 0.5)}}, o);
    sim.run(moves);
    sim.finish();
  }
  omp_set_num_threads(saved);
  const Vec3i d = blank.spec().dims;
  size_t cut = 0;
  for (int k = 0; k < d.z(); ++k)
    for (int j = 0; j < d.y(); ++j)
      for (int i = 0; i < d.x(); ++i) {
        ASSERT_EQ(one.get(i, j, k), two.get(i, j, k));
        ASSERT_EQ(one.moveAt(i, j, k), two.moveAt(i, j, k));
        cut += one.get(i, j, k) != blank.get(i, j, k);
      }
  EXPECT_GT(cut, 10000u);
#else
  GTEST_SKIP() << "built without OpenMP";
#endif
}

}  // namespace
}  // namespace voxcam::simulator
