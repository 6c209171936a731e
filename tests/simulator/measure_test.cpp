// Measurement unit tests: surface sampling, the attributed (voxel-guided) deviation against the
// voxel-free exact reference on lines, arcs and helices with ball, flat and bull cutters, and the
// uncut classification.
#include "simulator/measure.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "tests/simulator/measure_test_util.h"

namespace voxcam::simulator {
namespace {

using testutil::Cut;
using testutil::Program;

Mesh plate(double z0, double z1) {
  Aabb b;
  b.extend(Vec3d(0, 0, z0));
  b.extend(Vec3d(6, 6, z1));
  return testutil::boxMesh(b);
}

TEST(Measure, SamplingIsAreaUniformAndDeterministic) {
  Program p;
  p.rapid(-5, -5, 5);
  const Mesh part = testutil::sphereMesh(Vec3d(3, 3, 0), 2, 16, 32);
  MeasureOptions mo;
  mo.spacing = 0.05;
  Cut cut(p, "ball:2", "box:0,0,-3,6,6,3", 0.1, part, mo);
  double h = 0;
  const auto a = cut.measurer->sampleSurface(&h);
  const auto b = cut.measurer->sampleSurface();
  EXPECT_DOUBLE_EQ(h, 0.05);
  ASSERT_EQ(a.size(), b.size());
  double w = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].p, b[i].p);
    w += a[i].weight;
    // On its triangle's plane, normal outward (away from the centre).
    EXPECT_GT((a[i].p - Vec3d(3, 3, 0)).dot(a[i].n), 0);
  }
  EXPECT_NEAR(w, part.area(), 1e-9 * part.area());
  EXPECT_NEAR(double(a.size()), part.area() / (h * h), 0.02 * part.area() / (h * h));
  // Area-uniform: the fraction of samples above z = 1 matches the zone's area (2πR·(R − 1)).
  size_t above = 0;
  for (const auto& s : a) above += s.p.z() > 1 ? 1 : 0;
  EXPECT_NEAR(double(above) / double(a.size()), (2 * kPi * 2 * 1) / (4 * kPi * 4), 0.02);
}

// A pocket with lines, diagonal descents, arcs and a helix: the attributed deviation agrees with
// the voxel-free reference everywhere (within the stated uncertainty).
void compareWithExact(const std::string& tool) {
  Program p;
  p.rapid(1, 1, 2);
  p.feed(1, 1, 0.2);
  p.feed(5, 1.5, -0.05);              // diagonal descent: the golden-section sweep for flat/bull
  p.arc(5, 4.5, -0.05, 5, 3, false);  // half circle
  p.feed(2, 4.5, 0.1);
  p.arc(2, 1.5, -0.1, 2, 3, false);  // helical half circle
  p.feed(3, 3, -0.02);
  p.rapid(3, 3, 2);
  const double voxel = 0.1;
  Cut cut(p, tool, "box:0,0,-1,6,6,0.5", voxel, plate(-1, 0));
  SampleVector s = cut.measurer->sampleSurface();
  std::mt19937 rng(7);
  std::shuffle(s.begin(), s.end(), rng);
  int compared = 0;
  double worst = 0;
  for (const SurfaceSample& q : s) {
    if (q.n.z() < 0.9) continue;  // the floor, where the tools cut
    const PointDeviation a = cut.measurer->deviation(q.p, q.n);
    const PointDeviation e =
        cut.measurer->exactDeviation(q.p, q.n, std::abs(a.deviation) + 4 * voxel);
    ASSERT_TRUE(e.exact);
    EXPECT_TRUE(a.exact);
    worst = std::max(worst, std::abs(a.deviation - e.deviation));
    EXPECT_NEAR(a.deviation, e.deviation, cut.measurer->uncertainty())
        << tool << " at " << q.p.transpose();
    if (a.deviation < -1e-4) {
      EXPECT_EQ(a.move, e.move) << q.p.transpose();
    }
    if (++compared == 150) break;
  }
  std::printf("%s: attributed vs exact, worst |difference| %.2e mm over %d samples\n", tool.c_str(),
              worst, compared);
}

TEST(Measure, AttributedMatchesExactBall) { compareWithExact("ball:2"); }
TEST(Measure, AttributedMatchesExactFlat) { compareWithExact("flat:2"); }
TEST(Measure, AttributedMatchesExactBull) { compareWithExact("bull:2:0.5"); }

// A flat slot of known depth: deviation −depth on the slot floor, and the line that cut it.
TEST(Measure, FlatSlotDepthAndLine) {
  Program p;
  p.rapid(-2, 3.03, 2);
  p.feed(-2, 3.03, -0.137);
  const int slot = p.feed(8, 3.03, -0.137);
  p.rapid(8, 3.03, 2);
  Cut cut(p, "flat:1", "box:-0.5,-0.5,-1,6.5,6.5,0", 0.1, plate(-1, 0));
  const PointDeviation d = cut.measurer->deviation(Vec3d(2.71, 3.11, 0), Vec3d::UnitZ());
  EXPECT_NEAR(d.deviation, -0.137, 1e-6);
  ASSERT_NE(d.move, kNoMove);
  EXPECT_EQ(cut.sim->moves()[d.move].line, slot);
  EXPECT_TRUE(d.touched);
  // Beside the slot the floor is untouched: deviation 0 (the blank top is the part top).
  const PointDeviation u = cut.measurer->deviation(Vec3d(2.71, 5.2, 0), Vec3d::UnitZ());
  EXPECT_NEAR(u.deviation, 0, 1e-9);
  EXPECT_FALSE(u.touched);
}

// Passes over half the floor only: the other half keeps the blank's 0.3 mm and is uncut, apart
// from the scallop; the scallop statistics only see the finished half.
TEST(Measure, UnreachedMaterialIsUncutNotScallop) {
  Program p;
  p.rapid(-3, 0, 2);
  const double s = 0.4, R = 1;
  for (int k = 0; k * s <= 2.8; ++k) {
    p.rapid(-3, k * s, 2);
    p.feed(-3, k * s, 0);
    p.feed(9, k * s, 0);
    p.rapid(9, k * s, 2);
  }
  MeasureOptions mo;
  mo.scallopLimit = 0.05;
  Cut cut(p, "ball:2", "box:0,0,-1,6,6,0.3", 0.1, plate(-1, 0), mo);
  const Measurement m = cut.measurer->run();
  const double h = R - std::sqrt(R * R - s * s / 4);
  // Residual up to the limit is scallop by definition (INTERFACES.md: uncut is residual beyond
  // the limit), so on the last pass's flank the scallop reaches the limit, never beyond.
  EXPECT_LE(m.scallop.max, mo.scallopLimit + 1e-12);
  EXPECT_GT(m.scallop.max, h);
  double inner = 0;
  for (const SurfaceSample& q : m.samples)
    if (q.n.z() > 0.99 && q.p.y() > 0.4 && q.p.y() < 2.4) inner = std::max(inner, q.deviation);
  EXPECT_NEAR(inner, h, 0.1 * h);
  EXPECT_NEAR(m.uncutMax, 0.3, 1e-6);
  // Uncut: at least the floor beyond the last pass's tube (y > 2.8 + √(R² − (R − 0.3)²)).
  const double reach = 2.8 + std::sqrt(R * R - (R - 0.3) * (R - 0.3));
  EXPECT_GT(m.uncutArea, 6 * (6 - reach));
  for (const SurfaceSample& q : m.samples)
    if (q.n.z() > 0.99 && q.p.y() > reach + 0.05) {
      EXPECT_TRUE(q.flags & kSampleUncut) << q.p.transpose();
    }
  EXPECT_EQ(m.gougeMax, 0.0);
  EXPECT_NEAR(m.residual.max, 0.3, 1e-6);
}

}  // namespace
}  // namespace voxcam::simulator

namespace voxcam::simulator {
namespace {

// An L-profile (yz polygon) extruded along X from 0 to 6: a floor at z = 0 for y < 4 and a wall
// block y in [4, 6] up to z = 2; the inner corner is sharp.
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
  const int fan[4][2] = {{5, 0}, {0, 1}, {1, 2}, {2, 3}};  // from the reflex vertex P4
  for (const auto& f : fan) {
    m.triangles.emplace_back(6 + 4, 6 + f[0], 6 + f[1]);  // x = 6, normal +x
    m.triangles.emplace_back(4, f[1], f[0]);              // x = 0, normal −x
  }
  return m;
}

// A ball R = 1 finishes the floor up to the wall (centre 1 from it): the corner fillet it leaves
// (up to R high) is uncut (the ball cannot reach the corner), not scallop.
TEST(Measure, InnerCornerTighterThanTheBallIsUncut) {
  Program p;
  p.rapid(-2, -0.2, 3);
  for (int k = -1; k <= 15; ++k) {
    const double y = 0.2 * k;
    p.rapid(-2, y, 3);
    p.feed(-2, y, 0);
    p.feed(8, y, 0);
    p.rapid(8, y, 3);
  }
  const Mesh part = lPart();
  ASSERT_NEAR(part.volume(), 6 * (6 * 1 + 2 * 2), 1e-9);
  MeasureOptions mo;
  mo.scallopLimit = 0.02;
  Cut cut(p, "ball:2", "box:0,0,-1,6,6,2", 0.1, part, mo);
  const Measurement m = cut.measurer->run();
  const double h = 1 - std::sqrt(1 - 0.01);
  // The fillet's foot below the limit is scallop (residual within the limit); beyond it, uncut.
  EXPECT_LE(m.scallop.max, mo.scallopLimit + 1e-12);
  double inner = 0;
  for (const SurfaceSample& q : m.samples)
    if (q.n.z() > 0.99 && q.p.y() > 0.5 && q.p.y() < 2.8) inner = std::max(inner, q.deviation);
  EXPECT_NEAR(inner, h, 0.1 * h);
  // The fillet is up to R = 1 high along the floor's normal, but that stock lies over the wall
  // too: measured as the stock over each point (measure.h), the deepest is the corner's
  // R(√2 − 1) along the bisector.
  EXPECT_NEAR(m.uncutMax, std::sqrt(2.0) - 1, 0.05);
  for (const SurfaceSample& q : m.samples)
    if (q.deviation > 0.03) {
      EXPECT_TRUE(q.flags & kSampleUncut) << q.p.transpose();
    }
  // Floor strip and wall strip, each 6 long and 1 − u wide where the fillet 1 − √(1 − u²) > 0.02.
  const double u = std::sqrt(1 - 0.98 * 0.98);
  EXPECT_NEAR(m.uncutArea, 2 * 6 * (1 - u), 0.15 * 2 * 6 * (1 - u));
  EXPECT_EQ(m.gougeMax, 0.0);
}

}  // namespace
}  // namespace voxcam::simulator

namespace voxcam::simulator {
namespace {

// A pass 0.2 mm too low runs across the whole plate: along the side wall's normal the cut goes
// right through the part, but the gouge is 0.2 mm deep (nothing removed lies deeper inside).
TEST(Measure, GougeDepthIsDepthBelowThePartSurface) {
  Program p;
  p.rapid(-3, 3, 2);
  p.feed(-3, 3, -0.2);
  const int low = p.feed(9, 3, -0.2);
  p.rapid(9, 3, 2);
  Cut cut(p, "flat:2", "box:0,0,-1,6,6,0", 0.1, plate(-1, 0));
  const Measurement m = cut.measurer->run();
  ASSERT_EQ(m.gouges.size(), 1u);
  EXPECT_NEAR(m.gougeMax, 0.2, 1e-6);
  EXPECT_EQ(m.gouges[0].lines.front(), low);
  EXPECT_TRUE(m.gouges[0].confirmed);
  // The slot floor (2 × 6) and both walls' strips (2 × 2 × 0.2).
  EXPECT_NEAR(m.gouges[0].area, 12 + 0.8, 0.5);
  const PointDeviation wall = cut.measurer->deviation(Vec3d(0, 3.1, -0.1), -Vec3d::UnitX());
  EXPECT_NEAR(wall.deviation, -0.1, 1e-6);
}

}  // namespace
}  // namespace voxcam::simulator

namespace voxcam::simulator {
namespace {

// The bound's one voxel-dependent term: a second pass deeper than the first by less than one byte
// of the ramp (w/128) may never be attributed. Whatever the measurement then reads, it stays within
// the stated uncertainty of the truth.
TEST(Measure, SubByteDeeperPassStaysWithinTheBound) {
  const double voxel = 0.1, w = 2 * voxel;  // ramp 4 voxels: half-width 2 voxels
  for (const double frac : {0.3, 0.9, 1.5}) {
    const double dz = frac * w / 128;
    Program p;
    p.rapid(-2, 3.05, 2);
    p.feed(-2, 3.05, -0.1);
    p.feed(8, 3.05, -0.1);
    p.rapid(8, 3.05, 2);
    p.rapid(-2, 3.05, 2);
    p.feed(-2, 3.05, -0.1 - dz);
    p.feed(8, 3.05, -0.1 - dz);
    p.rapid(8, 3.05, 2);
    Cut cut(p, "flat:2", "box:0,0,-1,6,6,0", voxel, plate(-1, 0));
    const PointDeviation d = cut.measurer->deviation(Vec3d(2.97, 3.21, 0), Vec3d::UnitZ());
    EXPECT_NEAR(d.deviation, -0.1 - dz, cut.measurer->uncertainty()) << frac;
    std::printf("second pass %.2f byte deeper: error %.2e mm (bound %.2e)\n", frac,
                d.deviation + 0.1 + dz, cut.measurer->uncertainty());
  }
}

}  // namespace
}  // namespace voxcam::simulator

namespace voxcam::simulator {
namespace {

// A 4-axis program whose fine primitives exceed the cap: the pose budget coarsens, the stated
// uncertainty grows accordingly and still holds (ball R = 1 around a cylinder, passes every 0.5).
TEST(Measure, CoarserPoseBudgetWidensTheBound) {
  const double Rc = 3, R = 1, s = 0.5, voxel = 0.1;
  Program p;
  p.rapid(-1, 0, 5, 0);
  for (int k = -2; k <= 6; ++k) {
    p.rapid(k * s, 0, 5, 0);
    p.feed(k * s, 0, Rc, 0);
    for (int a = 45; a <= 360; a += 45) p.feed(k * s, 0, Rc, a);
    p.rapid(k * s, 0, 5, 360);
    p.rapid(k * s, 0, 5, 0);
  }
  MeasureOptions mo;
  mo.maxPrimitives = 2000;
  Cut cut(p, "ball:2", "cyl:-1.5,3.5,3.3", voxel, testutil::cylinderXMesh(0, 2, Rc, 720), mo);
  EXPECT_NEAR(cut.measurer->uncertainty(), voxel * (4.0 / 256 + 0.05 + 1e-4), 1e-12);
  // Between passes 0.5 and 1.0 at the mid-line: R − √(R² − s²/4), any angle.
  const double h = R - std::sqrt(R * R - s * s / 4);
  for (const double a : {0.1, 1.3, 2.9, 4.4}) {
    const Vec3d n(0, std::cos(a), std::sin(a));
    const PointDeviation d = cut.measurer->deviation(Vec3d(0.75, 0, 0) + Rc * n, n);
    EXPECT_NEAR(d.deviation, h, cut.measurer->uncertainty()) << a;
  }
}

}  // namespace
}  // namespace voxcam::simulator

namespace voxcam::simulator {
namespace {

// A plate whose side walls are the blank's side walls, finished over all four top edges by a ball
// whose tip never goes below the top: no gouge anywhere (exactly 0). At the edges the voxel field
// rounds the convex corner; the samples there (top face within a spacing of the edge, walls just
// below it) must still read the exact value, not a false gouge. Both grid-aligned and shifted by a
// fraction of a voxel.
TEST(Measure, ConvexEdgeOnTheBlankWallHasNoFalseGouge) {
  for (const double off : {0.0, 0.037}) {
    Program p;
    p.rapid(-2 + off, -1.3 + off, 2);
    for (int k = 0; k <= 43; ++k) {
      const double y = -1.3 + off + 0.2 * k;
      p.rapid(-2 + off, y, 2);
      p.feed(-2 + off, y, 0);
      p.feed(8 + off, y, 0);
      p.rapid(8 + off, y, 2);
    }
    Aabb b;
    b.extend(Vec3d(off, off, -1));
    b.extend(Vec3d(6 + off, 6 + off, 0));
    char blank[128];
    std::snprintf(blank, sizeof blank, "box:%g,%g,-1,%g,%g,0.3", off, off, 6 + off, 6 + off);
    const double voxel = 0.1;
    Cut cut(p, "ball:2", blank, voxel, testutil::boxMesh(b));
    const Measurement m = cut.measurer->run();
    const double unc = cut.measurer->uncertainty();
    EXPECT_LE(m.gougeMax, unc) << off;
    EXPECT_TRUE(m.gouges.empty()) << off;
    // Near the edges: the attributed reading against the voxel-free one.
    int compared = 0, candidates = 0;
    double worst = 0;
    for (const SurfaceSample& q : m.samples) {
      const Vec3d r = q.p - Vec3d(off, off, 0);
      const double edge = std::min({r.x(), 6 - r.x(), r.y(), 6 - r.y()});
      const bool nearEdge = q.n.z() > 0.99 ? edge < 0.15 : (q.n.z() > -0.5 && r.z() > -0.3);
      if (!nearEdge || compared >= 400 || candidates++ % 3) continue;
      const PointDeviation e = cut.measurer->exactDeviation(q.p, q.n, 0.5);
      worst = std::max(worst, std::abs(q.deviation - e.deviation));
      EXPECT_NEAR(q.deviation, e.deviation, unc) << q.p.transpose() << " n " << q.n.transpose();
      ++compared;
    }
    EXPECT_GT(compared, 100);
    std::printf(
        "edge on blank wall (offset %.3f): gouge %.2e, worst |attributed - exact| %.2e "
        "over %d edge samples\n",
        off, m.gougeMax, worst, compared);
  }
}

// A floor-and-wall corner (lPart: floor z = 0 for y < 4, wall y = 4) with stock left along both:
// a flat at z = 0.3 whose side stops 0.4 from the wall leaves a 0.3 layer on the floor and a 0.4
// layer on the wall. Along the normal, a floor sample inside the wall's band runs up the whole
// band (2 mm) and a wall sample inside the floor's band across the whole floor (4 mm); the stock
// over them is at most the corner's √(0.3² + 0.4²) = 0.5. Away from the corner the readings stay
// exact.
TEST(Measure, ResidualInAnLBandIsItsThicknessNotTheBandsLength) {
  Program p;
  p.rapid(-2, -1, 3);
  for (int k = 0; k <= 8; ++k) {
    const double y = std::min(-1 + 0.5 * k, 2.6);  // side at y + 1 ≤ 3.6
    p.rapid(-2, y, 3);
    p.feed(-2, y, 0.3);
    p.feed(8, y, 0.3);
    p.rapid(8, y, 3);
  }
  Cut cut(p, "flat:2", "box:0,0,-1,6,6,2", 0.1, lPart());
  const Measurement m = cut.measurer->run();
  double floorFar = 0, floorFarMin = 1, wallHigh = 0, wallHighMin = 1, corner = 0;
  for (const SurfaceSample& q : m.samples) {
    // The x faces are the blank's, and beyond them is air: stay farther than the corner's 0.5.
    if (q.p.x() < 0.6 || q.p.x() > 5.4) continue;
    if (q.n.z() > 0.99 && q.p.z() < 0.5) {  // the floor
      if (q.p.y() < 3.5) {
        floorFar = std::max(floorFar, q.deviation);
        floorFarMin = std::min(floorFarMin, q.deviation);
      } else {
        corner = std::max(corner, q.deviation);
        // Never less than the stock around it: the distance to the nearest air.
        const double dy = std::max(0.0, q.p.y() - 3.6);
        EXPECT_GE(q.deviation, std::hypot(0.3, dy) - 1e-6) << q.p.transpose();
      }
    } else if (q.n.y() < -0.99 && q.p.y() > 3.9) {  // the wall
      if (q.p.z() > 0.5) {
        wallHigh = std::max(wallHigh, q.deviation);
        wallHighMin = std::min(wallHighMin, q.deviation);
      } else {
        corner = std::max(corner, q.deviation);
        EXPECT_GE(q.deviation, std::hypot(0.4, std::max(0.0, 0.3 - q.p.z())) - 1e-6)
            << q.p.transpose();
      }
    }
  }
  EXPECT_NEAR(floorFar, 0.3, 1e-6);
  EXPECT_NEAR(floorFarMin, 0.3, 1e-6);
  EXPECT_NEAR(wallHigh, 0.4, 1e-6);
  EXPECT_NEAR(wallHighMin, 0.4, 1e-6);
  EXPECT_GE(corner, 0.45);
  EXPECT_LE(corner, 0.5 * 1.08);  // the fan's directions overestimate the nearest air slightly
  EXPECT_LE(m.residual.max, 0.5 * 1.08);
  std::printf("L band: floor %.6f wall %.6f corner max %.4f (truth 0.5; along the normal 2 / 4)\n",
              floorFar, wallHigh, corner);
}

// Roughing (flat, 0.3 mm on the floor, right up to the wall) then a ball R = 1 finishing the
// floor: in the corner the surface is the flat's 0.3 plateau and the ball's fillet, neither of
// which the ball can reach: uncut. The floor between passes is scallop.
TEST(Measure, RoughingAllowanceTheFinishingBallCannotReachIsUncut) {
  Program p;
  p.rapid(-2, -1, 3);
  for (int k = 0; k <= 8; ++k) {
    const double y = -1 + 0.5 * k;  // the flat's side reaches the wall (centre 3)
    p.rapid(-2, y, 3);
    p.feed(-2, y, 0.3);
    p.feed(8, y, 0.3);
    p.rapid(8, y, 3);
  }
  p.tool = 2;
  for (int k = -1; k <= 15; ++k) {
    const double y = 0.2 * k;
    p.rapid(-2, y, 3);
    p.feed(-2, y, 0);
    p.feed(8, y, 0);
    p.rapid(8, y, 3);
  }
  MeasureOptions mo;
  mo.scallopLimit = 0.02;
  Cut cut(p, {{1, "flat:2"}, {2, "ball:2"}}, "box:0,0,-1,6,6,2", 0.1, lPart(), mo);
  const Measurement m = cut.measurer->run();
  const double h = 1 - std::sqrt(1 - 0.01);
  EXPECT_LE(m.scallop.max, mo.scallopLimit + 1e-12);
  double inner = 0;
  int plateau = 0;
  for (const SurfaceSample& q : m.samples) {
    if (q.n.z() > 0.99 && q.p.y() > 0.5 && q.p.y() < 2.8) {
      inner = std::max(inner, q.deviation);
      EXPECT_FALSE(q.flags & kSampleUncut) << q.p.transpose();
    }
    if (q.deviation > 0.03) {
      EXPECT_TRUE(q.flags & kSampleUncut) << q.p.transpose();
    }
    // Where the plateau is nearer than the ball's sweep (y > 3 + √0.69): its 0.3 exactly.
    if (q.n.z() > 0.99 && q.p.y() > 3.86 && q.p.y() < 3.98 && q.p.x() > 0.3 && q.p.x() < 5.7) {
      ++plateau;
      EXPECT_NEAR(q.deviation, 0.3, 1e-6) << q.p.transpose();  // the flat's plateau
    }
  }
  EXPECT_GT(plateau, 20);
  EXPECT_NEAR(inner, h, 0.1 * h);
  EXPECT_GT(m.uncutMax, 0.29);
  EXPECT_EQ(m.gougeMax, 0.0);
}

}  // namespace
}  // namespace voxcam::simulator
