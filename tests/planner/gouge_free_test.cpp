// The gouge-free update against analytic parts: every finishing CL point is checked against the
// true surface by dense sampling under the tool (Cutter::signedDistance of surface points: < 0 is
// a gouge of that depth), for ball, flat, bull and vee cutters. The tolerances are the ones
// gouge_free.h states: ε_model (≤ voxel/64 + trilinear curvature error) on smooth surfaces, one
// ray spacing horizontally on vertical walls.
#include <gtest/gtest.h>

#include <functional>

#include "core/cutter.h"
#include "core/sdf_grid.h"
#include "planner/gouge_free.h"
#include "planner/machining_plane.h"
#include "planner/roughing.h"

using namespace voxcam;
using namespace voxcam::planner;

namespace {

double boxSdf(const Aabb& b, const Vec3d& p) {
  const Vec3d q = (p - b.center()).cwiseAbs() - 0.5 * b.size();
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

struct Part {
  const char* name;
  std::function<double(const Vec3d&)> sdf;  // Lipschitz ≤ 1
  std::function<double(double, double)> top;  // part top at (x, y); −inf off the part
  bool walls;  // has vertical walls (horizontal tolerance applies)
};

const Aabb kFoot{Vec3d(0, 0, 0), Vec3d(20, 20, 16)};

double offFoot(double x, double y) {
  return (x < 0 || y < 0 || x > 20 || y > 20) ? -kInf : 0;
}

std::vector<Part> parts() {
  std::vector<Part> p;
  p.push_back({"plane", [](const Vec3d& q) { return boxSdf(Aabb{Vec3d(0, 0, 0), Vec3d(20, 20, 5)}, q); },
               [](double x, double y) { return offFoot(x, y) + 5.0; }, true});
  p.push_back({"inclined",
               [](const Vec3d& q) {
                 const Vec3d n = Vec3d(-0.4, -0.2, 1).normalized();
                 return std::max(boxSdf(Aabb{Vec3d(0, 0, 0), Vec3d(20, 20, 16)}, q), n.dot(q - Vec3d(0, 0, 3)));
               },
               [](double x, double y) { return offFoot(x, y) + 3 + 0.4 * x + 0.2 * y; }, true});
  p.push_back({"hemisphere",
               [](const Vec3d& q) {
                 return std::min((q - Vec3d(10, 10, 2)).norm() - 6.0,
                                 boxSdf(Aabb{Vec3d(0, 0, 0), Vec3d(20, 20, 2)}, q));
               },
               [](double x, double y) {
                 const double r2 = (x - 10) * (x - 10) + (y - 10) * (y - 10);
                 return offFoot(x, y) + (r2 < 36 ? 2 + std::sqrt(36 - r2) : 2.0);
               },
               true});
  // z = 4 + a·sin(x/p)·cos(y/q), a = 1.5, p = 2, q = 3: slope ≤ a·√(1/p² + 1/q²) ≈ 0.9.
  p.push_back({"sinusoid",
               [](const Vec3d& q) {
                 const double f = 4 + 1.5 * std::sin(q.x() / 2) * std::cos(q.y() / 3);
                 const double L = std::sqrt(1 + 0.9 * 0.9);
                 return std::max(boxSdf(Aabb{Vec3d(0, 0, 0), Vec3d(20, 20, 8)}, q), (q.z() - f) / L);
               },
               [](double x, double y) { return offFoot(x, y) + 4 + 1.5 * std::sin(x / 2) * std::cos(y / 3); },
               true});
  p.push_back({"pocket",
               [](const Vec3d& q) {
                 return std::max(boxSdf(Aabb{Vec3d(0, 0, 0), Vec3d(20, 20, 6)}, q),
                                 -boxSdf(Aabb{Vec3d(6, 5, 2), Vec3d(14, 15, 9)}, q));
               },
               [](double x, double y) {
                 const bool in = x > 6 && x < 14 && y > 5 && y < 15;
                 return offFoot(x, y) + (in ? 2.0 : 6.0);
               },
               true});
  return p;
}

// A surface sample away from walls and edges (no jump of the top within 0.3 mm).
bool smoothAt(const Part& part, double x, double y) {
  const double z = part.top(x, y);
  for (const Vec2d& d : {Vec2d(0.3, 0), Vec2d(-0.3, 0), Vec2d(0, 0.3), Vec2d(0, -0.3)}) {
    const double zn = part.top(x + d.x(), y + d.y());
    if (!std::isfinite(zn) || std::abs(zn - z) > 0.5) return false;
  }
  return true;
}

// Min signed distance of the part top to the cutter with its tip at `tip` (all samples, and the
// smooth ones only): coarse grid, then a fine window around each coarse minimum.
struct Clear {
  double all = kInf, smooth = kInf;
};
Clear clearance(const Cutter& c, const Part& part, const Vec3d& tip) {
  const double R = c.radius() + 0.05;
  auto scan = [&](double cx, double cy, double half, double step, bool onlySmooth, Vec2d& arg) {
    double best = kInf;
    for (double y = cy - half; y <= cy + half + 1e-12; y += step)
      for (double x = cx - half; x <= cx + half + 1e-12; x += step) {
        if ((Vec2d(x, y) - tip.head<2>()).norm() > R) continue;
        const double z = part.top(x, y);
        if (!std::isfinite(z)) continue;
        if (onlySmooth && !smoothAt(part, x, y)) continue;
        const double d = c.signedDistance(Vec3d(x, y, z), tip);
        if (d < best) best = d, arg = Vec2d(x, y);
      }
    return best;
  };
  Clear r;
  Vec2d arg = tip.head<2>();
  r.all = scan(tip.x(), tip.y(), R, 0.1, false, arg);
  if (std::isfinite(r.all)) r.all = std::min(r.all, scan(arg.x(), arg.y(), 0.15, 0.005, false, arg));
  arg = tip.head<2>();
  r.smooth = scan(tip.x(), tip.y(), R, 0.1, true, arg);
  if (std::isfinite(r.smooth)) r.smooth = std::min(r.smooth, scan(arg.x(), arg.y(), 0.15, 0.005, true, arg));
  return r;
}

constexpr double kSmoothTol = 0.03;

struct Result {
  double maxGouge = 0, maxSmoothGouge = 0, maxAir = 0;
  int checked = 0;
};

Result run(const Part& part, const std::string& tool, double voxel, int stride) {
  const Cutter c = Cutter::parse(tool);
  const GridSpec gs = GridSpec::covering(kFoot.grown(0), voxel, 3 * voxel);
  const SdfGrid grid = SdfGrid::fromSdf(gs, part.sdf);
  const MachiningPlane plane = MachiningPlane::above(kFoot, 1.0, c.radius() + voxel);
  const HeightMap layout = rayGrid(plane, voxel);
  const HeightMap top = castHeightMap(grid, plane, layout);
  const DropKernel k = makeDropKernel(c, voxel, 4);
  const DropMap dm(top, k);
  const Region region = silhouetteRegion(top, c.radius());
  FinishingOptions fo;
  fo.interval = 1.3;
  fo.angleDeg = 17;
  const auto passes = finishingPasses(dm, nullptr, region, 0.0, fo);
  if (std::string(part.name) == "pocket") {
    EXPECT_NEAR(top.sample(10, 10), 2.0, 0.01);
  }
  Result r;
  int n = 0;
  for (const auto& p : passes)
    for (const Vec3d& q : p) {
      if (n++ % stride) continue;
      const Clear cl = clearance(c, part, q);
      if (!std::isfinite(cl.all)) continue;
      ++r.checked;
      r.maxGouge = std::max(r.maxGouge, -cl.all);
      if (std::isfinite(cl.smooth)) r.maxSmoothGouge = std::max(r.maxSmoothGouge, -cl.smooth);
      if (q.z() > 1e-6) r.maxAir = std::max(r.maxAir, cl.all);  // at the floor it rests on the table
    }
  return r;
}

}  // namespace

class GougeFree : public ::testing::TestWithParam<std::tuple<int, const char*>> {};

TEST_P(GougeFree, AnalyticSurface) {
  const Part part = parts()[size_t(std::get<0>(GetParam()))];
  const std::string tool = std::get<1>(GetParam());
  const double voxel = 0.25;
  const Result r = run(part, tool, voxel, 7);
  ASSERT_GT(r.checked, 200);
  // Vertical walls and edges: the cutter's side may enter by less than one ray spacing
  // (gouge_free.h (3)); smooth surfaces: ε_model + the second-order sampling term (2).
  EXPECT_LT(r.maxGouge, voxel) << part.name << " " << tool;
  // Sharp cutter features (the flat end's corner, the vee's tip) may sit up to half a cell
  // diagonal from the nearest ray: first order, ≤ s/√2 (gouge_free.h (2)).
  const bool sharp = tool.rfind("flat", 0) == 0 || tool.rfind("vee", 0) == 0;
  EXPECT_LT(r.maxSmoothGouge, sharp ? voxel / std::sqrt(2.0) : kSmoothTol) << part.name << " " << tool;
  // Contact: every CL point above the table touches the part (ray sample within the model error).
  EXPECT_LT(r.maxAir, 0.02) << part.name << " " << tool;
  std::printf("%-10s %-10s checked %4d  max gouge %.4f (smooth %.4f)  max air %.4f mm\n", part.name,
              tool.c_str(), r.checked, r.maxGouge, r.maxSmoothGouge, r.maxAir);
}

INSTANTIATE_TEST_SUITE_P(PartsAndTools, GougeFree,
                         ::testing::Combine(::testing::Range(0, 5),
                                            ::testing::Values("ball:6", "flat:6", "bull:6:1",
                                                              "vee:6:90")));

TEST(GougeFreeKernel, BallOnPlaneIsExact) {
  // A ball over a flat height map: tip exactly at the plane, anywhere on the lattice.
  HeightMap m(Vec2d(0, 0), 0.1, 100, 100, 3.0f);
  const Cutter c = Cutter::ball(4);
  const DropKernel k = makeDropKernel(c, 0.1, 4);
  const DropMap dm(m, k);
  std::vector<Vec3d> pts = {Vec3d(5.0, 5.0, 0), Vec3d(5.013, 4.97, 0), Vec3d(3.3, 6.1, 0)};
  DropRequest req;
  req.part = &dm;
  dropPoints(req, pts);
  // Off-cell points sit below the plane by the ball's height at the nearest ray, ≤ s²/(4R).
  EXPECT_NEAR(pts[0].z(), 3.0, 1e-6);
  for (const auto& p : pts) {
    EXPECT_LE(p.z(), 3.0 + 1e-6);
    EXPECT_GE(p.z(), 3.0 - 0.01 / 8 - 1e-6);
  }
  // A single spike of 1 mm at (5, 5): a ball of radius 2 centred 1.5 mm away (r = 1.5) sits at
  // 4 − h(1.5) = 4 − (2 − √(4 − 2.25)).
  m.at(50, 50) = 4.0f;
  const DropMap dm2(m, k);
  req.part = &dm2;
  std::vector<Vec3d> q = {Vec3d(6.5, 5.0, 0)};
  dropPoints(req, q);
  EXPECT_NEAR(q[0].z(), 4.0 - (2.0 - std::sqrt(4.0 - 2.25)), 1e-5);
}

TEST(GougeFreeKernel, AllowanceGrowsTheCutter) {
  HeightMap m(Vec2d(0, 0), 0.1, 100, 100, 2.0f);
  const Cutter c = Cutter::flat(4);
  const DropKernel k = makeDropKernel(c, 0.1, 2, 0.5);
  const DropMap dm(m, k);
  DropRequest req;
  req.part = &dm;
  std::vector<Vec3d> pts = {Vec3d(5, 5, 0)};
  dropPoints(req, pts);
  EXPECT_NEAR(pts[0].z(), 2.5, 1e-3);  // the tip stays an allowance above the floor
}

TEST(GougeFreeKernel, DepthOfCutFromBlank) {
  HeightMap part(Vec2d(0, 0), 0.1, 60, 60, 0.0f), blank(Vec2d(0, 0), 0.1, 60, 60, 10.0f);
  const Cutter c = Cutter::flat(2);
  const DropKernel k = makeDropKernel(c, 0.1, 1);
  const DropMap pm(part, k), bm(blank, k);
  DropRequest req;
  req.part = &pm;
  req.blank = &bm;
  req.depthOfCut = 1.5;
  std::vector<Vec3d> pts = {Vec3d(3, 3, 0)};
  dropPoints(req, pts);
  EXPECT_NEAR(pts[0].z(), 8.5, 1e-5);
}

TEST(GougeFreeKernel, StampLowersStockByTheCutterShape) {
  HeightMap blank(Vec2d(0, 0), 0.1, 101, 101, 10.0f);
  const Cutter c = Cutter::ball(4);
  const DropKernel k = makeDropKernel(c, 0.1, 1);
  DropMap dm(blank, k);
  stampPoints(dm, {Vec3d(5, 5, 8)});
  const HeightMap out = dm.heightMap();
  EXPECT_NEAR(out.at(50, 50), 8.0, 1e-6);
  EXPECT_NEAR(out.at(60, 50), 8.0 + c.heightAt(1.0), 1e-5);
  EXPECT_NEAR(out.at(50, 50 + 19), 8.0 + c.heightAt(1.9), 1e-5);
  EXPECT_EQ(out.at(50 + 25, 50), 10.0f);  // outside the cutter: untouched
  // Roughing at one level over a flat stock cuts it down to that level everywhere it reaches.
  HeightMap part(Vec2d(0, 0), 0.1, 101, 101, 0.0f);
  const DropKernel kf = makeDropKernel(Cutter::flat(2), 0.1, 2), kg = makeDropKernel(Cutter::flat(2), 0.1, 2, 0.2);
  const DropMap pg(part, kg);
  DropMap stock(blank, kf);
  RoughingOptions ro;
  ro.stepdown = 3;
  ro.stepover = 0.8;
  const auto passes = roughingPasses(pg, stock, 0.0, ro);
  ASSERT_FALSE(passes.empty());
  const HeightMap after = stock.heightMap();
  // Levels 7, 4, 1, then the floor where the grown cutter leaves the allowance: 0.2.
  for (int j = 10; j <= 90; j += 10)
    for (int i = 10; i <= 90; i += 10) EXPECT_NEAR(after.at(i, j), 0.2, 1e-3) << i << "," << j;
}

// A CL point several cells outside the height map whose cutter still overlaps the map's edge row
// must be lifted by that row (the stencil padding covers the cutter's whole reach).
TEST(GougeFreeEdge, CutterOverhangingTheMapEdgeIsLifted) {
  HeightMap hm(Vec2d(0, 0), 0.25, 40, 40, 10.0f);
  const Cutter c = Cutter::parse("ball:4");
  const DropKernel k = makeDropKernel(c, 0.25, 2);
  const DropMap dm(hm, k);
  DropRequest r;
  r.part = &dm;
  r.floorZ = 0;
  std::vector<Vec3d> pts = {Vec3d(5, -1.5, 0), Vec3d(5, -1.0, 0), Vec3d(-1.25, -1.25, 0),
                            Vec3d(5, -2.125, 0)};
  dropPoints(r, pts);
  // Nearest map cell at distance d from the axis: tip = 10 − (R − √(R² − d²)).
  auto tip = [](double d) { return 10 - (2 - std::sqrt(4 - d * d)); };
  EXPECT_NEAR(pts[0].z(), tip(1.5), 1e-5);
  EXPECT_NEAR(pts[1].z(), tip(1.0), 1e-5);
  EXPECT_NEAR(pts[2].z(), tip(1.25 * std::sqrt(2.0)), 1e-5);
  EXPECT_NEAR(pts[3].z(), 0.0, 1e-12);  // farther than R from every cell: down to the floor
}
