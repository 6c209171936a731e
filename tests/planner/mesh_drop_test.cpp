// Exact drop-cutter on the mesh (planner/mesh_drop.h) against analytic contacts, and the planner's
// finishing pass over a convex ridge and a V groove between rays (the compound part's creases):
// every CL point checked against the analytic drop — no gouge beyond the documented tolerance,
// on the mesh (CGAL distance) too, and contact within tolerance.
#include "planner/mesh_drop.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/cutter.h"
#include "core/errors.h"
#include "core/mesh_query.h"
#include "planner/plan_job.h"
#include "planner/stencil_maps.h"
#include "planner/test_parts.h"

using namespace voxcam;
using namespace voxcam::planner;

namespace {

// A W × H block whose top is two planes meeting along a slanted line from (0, y0) to (W, y1) at
// height zr: z = zr − m·dist (m > 0: a convex ridge; m < 0: a V groove), dist the plan distance
// from the line. Closed, outward, the ridge an edge of the mesh (the analytic top is exact).
struct Roof {
  double W = 24, H = 20, y0 = 8.3, y1 = 12.1, zr = 10, m = 0.6;
  Vec2d dir() const { return Vec2d(W, y1 - y0).normalized(); }
  double dist(double x, double y) const {  // signed, > 0 on the side of y = H
    const Vec2d d = dir();
    return d.x() * (y - y0) - d.y() * x;
  }
  double z(double x, double y) const { return zr - m * std::abs(dist(x, y)); }
  Mesh mesh() const {
    Mesh s;
    auto v = [&](double x, double y, double zz) {
      s.vertices.emplace_back(x, y, zz);
      return int(s.vertices.size()) - 1;
    };
    const int b0 = v(0, 0, 0), b1 = v(W, 0, 0), b2 = v(W, H, 0), b3 = v(0, H, 0);
    const int t0 = v(0, 0, z(0, 0)), t1 = v(W, 0, z(W, 0)), t2 = v(W, H, z(W, H)),
              t3 = v(0, H, z(0, H));
    const int r0 = v(0, y0, zr), r1 = v(W, y1, zr);
    for (const auto& t :
         {Eigen::Vector3i(b0, b3, b2), Eigen::Vector3i(b0, b2, b1),  // bottom
          Eigen::Vector3i(t0, t1, r1), Eigen::Vector3i(t0, r1, r0),  // top, y < ridge
          Eigen::Vector3i(r0, r1, t2), Eigen::Vector3i(r0, t2, t3),  // top, y > ridge
          Eigen::Vector3i(b0, b1, t1), Eigen::Vector3i(b0, t1, t0),  // y = 0
          Eigen::Vector3i(b2, b3, t3), Eigen::Vector3i(b2, t3, t2),  // y = H
          Eigen::Vector3i(b1, b2, t2), Eigen::Vector3i(b1, t2, r1),  // x = W
          Eigen::Vector3i(b1, r1, t1), Eigen::Vector3i(b0, t0, r0),  // x = 0
          Eigen::Vector3i(b0, r0, t3), Eigen::Vector3i(b0, t3, b3)})
      s.triangles.push_back(t);
    return s;
  }
  // Analytic lowest tip z of a ball (radius R) or a flat end (radius R) centred over (x, y), away
  // from the block's outer edges.
  double ballDrop(double x, double y, double R) const {
    const double d = std::abs(dist(x, y)), a = std::abs(m), k = std::sqrt(1 + m * m);
    if (m < 0) return zr + a * d + R * k - R;  // V: on both faces, the higher offset plane
    if (d < R * a / k) return zr + std::sqrt(R * R - d * d) - R;  // on the ridge line
    return zr - a * d + R * k - R;                                // on the face
  }
  // A bull nose (flat bottom to r1, corner radius rc): on the ridge line while the face's own
  // contact, r1 + rc·sin θ uphill of the axis, would cross it; in the V the higher of the two
  // planes' drops, each z(c) + r1·tan θ + rc/cos θ − rc.
  double bullDrop(double x, double y, double r1, double rc) const {
    const double d = std::abs(dist(x, y)), a = std::abs(m), k = std::sqrt(1 + m * m);
    if (m < 0) return zr + a * d + r1 * a + rc * k - rc;
    const double contact = r1 + rc * a / k;
    if (d >= contact) return zr - a * d + r1 * a + rc * k - rc;
    const double u = std::max(d - r1, 0.0);
    return zr - (rc - std::sqrt(rc * rc - u * u));
  }
  double flatDrop(double x, double y, double R) const {
    const double d = std::abs(dist(x, y)), a = std::abs(m);
    if (m < 0) return zr + a * (d + R);
    return d <= R ? zr : zr - a * (d - R);
  }
  bool interior(double x, double y, double margin) const {
    return x > margin && y > margin && x < W - margin && y < H - margin;
  }
};

}  // namespace

TEST(MeshDrop, BallAndFlatMatchTheAnalyticDropOnARidgeAndAGroove) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ux(2.5, 21.5), uy(2.5, 17.5);
  for (const double m : {0.6, -0.6, 2.5}) {
    Roof roof;
    roof.m = m;
    roof.zr = m > 1 ? 30 : 10;  // the faces stay above the block's bottom
    const Mesh mesh = roof.mesh();
    const MeshDrop ball(mesh, Cutter::parse("ball:3"));
    const MeshDrop flat(mesh, Cutter::parse("flat:4"));
    for (int n = 0; n < 2000; ++n) {
      const double x = ux(rng), y = uy(rng);
      ASSERT_NEAR(ball.dropZ(x, y), roof.ballDrop(x, y, 1.5), 1e-9) << m << " " << x << " " << y;
      ASSERT_NEAR(flat.dropZ(x, y), roof.flatDrop(x, y, 2.0), 1e-9) << m << " " << x << " " << y;
    }
  }
  // Nothing under the cutter: −inf; a profile with a concave kink has no exact drop here (bull
  // and the other convex profiles: mesh_drop_profile_test.cpp).
  const Mesh box = boxMesh(Aabb{Vec3d(0, 0, 0), Vec3d(4, 4, 2)});
  EXPECT_EQ(MeshDrop(box, Cutter::parse("ball:2")).dropZ(10, 10), -kInf);
  EXPECT_DOUBLE_EQ(MeshDrop(box, Cutter::parse("ball:2")).dropZ(4.5, 2), 2 + std::sqrt(0.75) - 1);
  const Cutter concave =
      Cutter::parse(R"({"R1": 1, "R2": 0, "beta1_deg": 60, "beta2_deg": 45, "L": 2})");
  EXPECT_FALSE(MeshDrop::supports(concave));
  EXPECT_THROW(MeshDrop(box, concave), InputError);
}

TEST(MeshDrop, BullMatchesTheAnalyticDropOnARidgeAndAGroove) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ux(3.5, 20.5), uy(3.5, 16.5);
  for (const double m : {0.6, -0.6, 2.5}) {
    Roof roof;
    roof.m = m;
    roof.zr = m > 1 ? 30 : 10;
    const Mesh mesh = roof.mesh();
    const MeshDrop bull(mesh, Cutter::parse("bull:6:1"));
    const MeshDrop thin(mesh, Cutter::parse("bull:6:0.5"));
    for (int n = 0; n < 2000; ++n) {
      const double x = ux(rng), y = uy(rng);
      ASSERT_NEAR(bull.dropZ(x, y), roof.bullDrop(x, y, 2, 1), 1e-9) << m << " " << x << " " << y;
      ASSERT_NEAR(thin.dropZ(x, y), roof.bullDrop(x, y, 2.5, 0.5), 1e-9) << m << " " << x;
    }
  }
}

TEST(MeshDrop, BallOnASphereMatchesTheOffsetSphere) {
  // A fine UV sphere: the exact drop on its triangles stays within the chordal error of the
  // tessellation from the analytic offset (R + ρ)·cos, and never below the inscribed polyhedron.
  const double rho = 5, R = 1.5;
  const Mesh s = sphereMesh(Vec3d(0, 0, 0), rho, 180, 360);
  const MeshDrop d(s, Cutter::parse("ball:3"));
  const double chord = rho * (1 - std::cos(kPi / 180));  // sagitta of one ring
  for (double r = 0; r < 4.5; r += 0.37) {
    const double truth = std::sqrt((rho + R) * (rho + R) - r * r) - R;
    EXPECT_NEAR(d.dropZ(r * 0.6, r * 0.8), truth, 1.5 * chord) << r;
  }
}

namespace {

// Plans a ball finish over the roof and returns, over the interior finishing feed points, the
// worst gouge (analytic drop − z, > 0 cuts the part) and the worst air gap (z − drop).
struct Check {
  double gouge = -kInf, gap = -kInf, meshGouge = -kInf;
  double gougeNear = -kInf;  // CL points whose cutter reaches the ridge (re-dropped on the mesh)
  size_t n = 0;
  PlanStats st;
};
Check planRoof(const Roof& roof, bool meshDrop, const std::string& tool = "ball:3") {
  const Mesh mesh = roof.mesh();
  PlanOptions o;
  o.voxel = 0.4;  // the compound scene's plan voxel; rays at half of it as `voxcam run` uses
  o.raySpacing = 0.2;
  o.sub = 1;
  o.finishTool = tool;
  o.stepover = 0.5;
  o.angleDeg = 90;
  o.meshDrop = meshDrop;
  o.blank = "box:0,0,0,24,20," + std::to_string(roof.zr + std::max(0.0, -roof.m) * 12 + 1);
  const PlanResult r = planMesh(mesh, o);
  Check c;
  c.st = r.stats;
  const Cutter cut = Cutter::parse(tool);
  const double R = cut.radius();
  const MeshQuery q(mesh);
  for (const auto& p : r.toolpath.operations.back().points) {
    if (p.kind == gcode::PointKind::Rapid || !roof.interior(p.p.x(), p.p.y(), R + 0.5)) continue;
    const double truth = cut.kind() == CutterKind::Ball ? roof.ballDrop(p.p.x(), p.p.y(), R)
                         : cut.kind() == CutterKind::Bull
                             ? roof.bullDrop(p.p.x(), p.p.y(), cut.params().R1, cut.params().R2)
                             : roof.flatDrop(p.p.x(), p.p.y(), R);
    c.gouge = std::max(c.gouge, truth - p.p.z());
    if (std::abs(roof.dist(p.p.x(), p.p.y())) < R)
      c.gougeNear = std::max(c.gougeNear, truth - p.p.z());
    c.gap = std::max(c.gap, p.p.z() - truth);
    if (cut.kind() == CutterKind::Ball)  // CGAL: the centre stays R from the triangles
      c.meshGouge =
          std::max(c.meshGouge, R - q.unsignedDistance(Vec3d(p.p.x(), p.p.y(), p.p.z() + R)));
    ++c.n;
  }
  return c;
}

}  // namespace

// Documented in mesh_drop.h: CL points re-dropped on the mesh are gouge-free on it to float
// rounding (kExactTol); the rest keep the height map's guarantees (gouge_free.h): on planes the
// voxel model's quantisation, voxel/64 = 6.25 µm at 0.4 mm.
constexpr double kExactTol = 1e-4;                  // mm
constexpr double kGougeTol = 0.4 / 64 + kExactTol;  // mm
constexpr double kContactTol = 0.01;                // mm

TEST(MeshDrop, FinishingOverARidgeBetweenRaysIsGougeFreeAndTouches) {
  Roof roof;  // slopes 0.6 (31°) meeting in a ridge slanted across the rays
  const Check without = planRoof(roof, false);
  const Check with = planRoof(roof, true);
  ASSERT_GT(with.n, 1000u);  // feed points after collinear removal
  // Without the mesh drop the ball dips into the ridge wherever it falls between rays (up to
  // m·s/2 = 0.06 mm): the test bites.
  EXPECT_GT(without.gouge, 0.02);
  EXPECT_GT(without.gougeNear, 0.02);
  EXPECT_LE(with.gougeNear, kExactTol);
  EXPECT_LE(with.gouge, kGougeTol);
  EXPECT_LE(with.meshGouge, kGougeTol);
  EXPECT_LE(with.gap, kContactTol);
  EXPECT_GT(with.st.meshLifted, 100u);
  EXPECT_GT(with.st.meshChecked, with.st.meshLifted);
}

TEST(MeshDrop, FinishingInAVGrooveIsGougeFreeAndTouches) {
  Roof groove;
  groove.m = -0.6;  // the ball rests on both faces, off the crease
  const Check c = planRoof(groove, true);
  ASSERT_GT(c.n, 100u);
  EXPECT_LE(c.gouge, kGougeTol);
  EXPECT_LE(c.meshGouge, kGougeTol);
  EXPECT_LE(c.gap, kContactTol);
}

// The bull nose of issue 23 (bull:6:1): its flat bottom rides the ridge line, which the rays
// miss by up to m·s/2. After liftOnMesh the points whose cutter reaches the ridge are gouge-free
// on the mesh (the roof's analytic drop) to float rounding and touch it.
TEST(MeshDrop, BullFinishingOverARidgeBetweenRaysIsGougeFreeAndTouches) {
  Roof roof;
  const Check without = planRoof(roof, false, "bull:6:1");
  const Check with = planRoof(roof, true, "bull:6:1");
  ASSERT_GT(with.n, 500u);
  EXPECT_GT(without.gougeNear, 0.02);  // the test bites
  EXPECT_LE(with.gougeNear, 1e-9);
  EXPECT_LE(with.gouge, kGougeTol);
  EXPECT_LE(with.gap, kContactTol);
  EXPECT_GT(with.st.meshLifted, 100u);
  Roof groove;
  groove.m = -0.6;
  const Check v = planRoof(groove, true, "bull:6:1");
  ASSERT_GT(v.n, 50u);  // straight passes: few points after collinear removal
  EXPECT_LE(v.gouge, kGougeTol);
  EXPECT_LE(v.gap, kContactTol);
}

TEST(MeshDrop, FlatEndOverARidgeIsGougeFreeAndTouches) {
  Roof roof;
  const Check c = planRoof(roof, true, "flat:4");
  ASSERT_GT(c.n, 100u);
  EXPECT_LE(c.gouge, kGougeTol);
  EXPECT_LE(c.gap, kContactTol);
}

// sharpCells' interior fast path (pointer offsets, early outs) gives the bounds-checked
// reference's mask bit for bit: on a map with smooth bends, steep walls, convex and concave
// kinks, and holes of air, for a ball (the steep-cell bend test) and without one.
TEST(SharpCells, InteriorPathMatchesTheReference) {
  const HeightMap top = testcases::mixedTopMap();
  for (const double ballR : {3.0, 0.0})
    for (const double tol : {0.005, 0.0005}) {
      const std::vector<uint8_t> fast = sharpCells(top, tol, ballR);
      const std::vector<uint8_t> ref = detail::sharpCellsReference(top, tol, ballR);
      ASSERT_EQ(fast.size(), ref.size());
      size_t differ = 0, n = 0;
      for (size_t c = 0; c < ref.size(); ++c) {
        differ += fast[c] != ref[c];
        n += ref[c];
      }
      EXPECT_EQ(differ, 0u) << "ball " << ballR << " tol " << tol;
      // Both kinds of cell are there: the comparison covers each branch's outcome.
      EXPECT_GT(n, ref.size() / 20) << ballR;
      EXPECT_LT(n, ref.size() * 9 / 10) << ballR;
    }
}
