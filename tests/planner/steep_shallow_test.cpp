// Steep-and-shallow finishing (planner/steep_shallow.h) on an analytic part: a 70° ramp between
// two plateaus (kinks on mesh vertices, so the mesh is exactly the profile). A raster whose
// stepover runs up the ramp leaves s/cos(70°) on the flank, 0.12 mm scallops for a 3 mm ball at
// s = 0.4; the contours keep the flank within the raster's own stepover. Every CL point and every
// move is checked against the analytic profile (no gouge), and the scallop on the flank is
// computed from the swept balls.
#include "planner/steep_shallow.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "core/errors.h"
#include "planner/gouge_free.h"
#include "planner/mesh_drop.h"
#include "planner/plan_job.h"
#include "planner/test_parts.h"

using namespace voxcam;
using namespace voxcam::planner;

namespace {

constexpr double kZ0 = 2, kX0 = 8, kX1 = 11;  // ramp from (8, 2) to (11, 2 + 3·tan 70°)
const double kSlope = std::tan(70 * kPi / 180);
const double kZ1 = kZ0 + (kX1 - kX0) * kSlope;
constexpr double kR = 1.5;  // ball:3

double profile(double x) { return x < kX0 ? kZ0 : x > kX1 ? kZ1 : kZ0 + (x - kX0) * kSlope; }

// Distance from (x, z) to the profile polyline (the part is below it).
double profileDistance(double x, double z) {
  auto seg = [](double px, double pz, double ax, double az, double bx, double bz) {
    const double dx = bx - ax, dz = bz - az;
    const double t = std::clamp(((px - ax) * dx + (pz - az) * dz) / (dx * dx + dz * dz), 0.0, 1.0);
    return std::hypot(px - ax - t * dx, pz - az - t * dz);
  };
  const double d = std::min({seg(x, z, -100, kZ0, kX0, kZ0), seg(x, z, kX0, kZ0, kX1, kZ1),
                             seg(x, z, kX1, kZ1, 100, kZ1)});
  return z >= profile(x) ? d : -d;
}

// Signed distance to the part: the profile extruded over the mesh's 0 ≤ x ≤ kL, 0 ≤ y ≤ kW (beside
// it the tool may drop below the plateau, which is no gouge). Exact near the sides, which lie on
// the plateaus, far from the ramp.
constexpr double kL = 20, kW = 14;
double partDistance(double x, double y, double z) {
  const double out = std::hypot(std::max({0.0, -x, x - kL}), std::max({0.0, -y, y - kW}));
  const double d2 = profileDistance(std::clamp(x, 0.0, kL), z);
  if (out == 0) return d2;
  return d2 >= 0 ? std::hypot(out, d2) : out;
}

// Ball centres along the finishing feed moves, every 0.02 mm.
std::vector<Vec3d> sweptCentres(const gcode::Operation& op) {
  std::vector<Vec3d> out;
  for (size_t k = 1; k < op.points.size(); ++k) {
    if (op.points[k].kind == gcode::PointKind::Rapid) continue;
    const Vec3d a = op.points[k - 1].p.head<3>(), b = op.points[k].p.head<3>();
    const int n = std::max(1, int(std::ceil((b - a).norm() / 0.02)));
    for (int i = 0; i <= n; ++i) out.push_back(a + (b - a) * (double(i) / n) + Vec3d(0, 0, kR));
  }
  return out;
}

struct Result {
  double worstGouge = 0;        // mm, most negative clearance of a swept ball from the profile
  double flankScallop = 0;      // mm, max residual along the normal on the ramp's middle
  double plateauScallop = 0;    // mm, on the lower plateau away from the corner and edges
  PlanStats stats;
};

Result planRamp(FinishStrategy strategy, double angleDeg) {
  const Mesh part = heightFieldMesh([](double x, double) { return profile(x); }, 0, kL, 0, kW,
                                    200, 140, 0.0);
  PlanOptions o;
  o.voxel = 0.25;
  o.raySpacing = 0.125;
  o.sub = 2;
  o.finishTool = "ball:3";
  o.stepover = 0.4;
  o.angleDeg = angleDeg;
  o.strategy = strategy;
  o.blank = "box:0,0,0,20,14," + std::to_string(kZ1 + 0.5);
  const PlanResult r = planMesh(part, o);
  const gcode::Operation& op = r.toolpath.operations.back();
  Result res;
  res.stats = r.stats;
  const std::vector<Vec3d> C = sweptCentres(op);
  // Buckets of 0.5 mm in plan view for the scallop search.
  std::map<std::pair<int, int>, std::vector<Vec3d>> buckets;
  for (const Vec3d& c : C) {
    res.worstGouge = std::min(res.worstGouge, partDistance(c.x(), c.y(), c.z()) - kR);
    buckets[{int(std::floor(c.x() / 0.5)), int(std::floor(c.y() / 0.5))}].push_back(c);
  }
  // Residual along the normal at q: the first entry of a swept ball into the normal line.
  auto residual = [&](const Vec3d& q, const Vec3d& n) {
    double best = kInf;
    const int bi = int(std::floor(q.x() / 0.5)), bj = int(std::floor(q.y() / 0.5));
    for (int dj = -4; dj <= 4; ++dj)
      for (int di = -4; di <= 4; ++di) {
        const auto it = buckets.find({bi + di, bj + dj});
        if (it == buckets.end()) continue;
        for (const Vec3d& c : it->second) {
          const Vec3d d = c - q;
          const double along = d.dot(n), perp2 = (d - along * n).squaredNorm();
          if (perp2 >= kR * kR) continue;
          best = std::min(best, along - std::sqrt(kR * kR - perp2));
        }
      }
    return best;
  };
  const Vec3d nFlank = Vec3d(-kSlope, 0, 1).normalized();
  for (double z = kZ0 + 1.5; z <= kZ1 - 1.5; z += 0.05)
    for (double y = 3; y <= 11; y += 0.1) {
      const Vec3d q(kX0 + (z - kZ0) / kSlope, y, z);
      res.flankScallop = std::max(res.flankScallop, residual(q, nFlank));
    }
  for (double x = 2; x <= kX0 - 2.5; x += 0.05)
    for (double y = 3; y <= 11; y += 0.1)
      res.plateauScallop = std::max(res.plateauScallop, residual(Vec3d(x, y, kZ0), Vec3d(0, 0, 1)));
  return res;
}

}  // namespace

// The stepover runs up the ramp (rows along Y): the raster's flank scallop is
// R − √(R² − (s/2cos70°)²) ≈ 0.12 mm; contours dz = s·sin45° apart leave 7.6 µm, plus at most one
// fine lattice step of air (7.3 µm normal to the flank).
TEST(SteepShallow, RampAcrossTheRowsMeetsTheScallopTargetWithoutGouge) {
  const Result raster = planRamp(FinishStrategy::Raster, 90);
  const Result ss = planRamp(FinishStrategy::SteepAndShallow, 90);
  // Rows snap to the 0.0625 mm lattice: 0.375 or 0.4375 mm apart, 1.10 or 1.28 on the flank.
  auto cusp = [](double s) { return kR - std::sqrt(kR * kR - s * s / 4); };
  const double c70 = std::cos(70 * kPi / 180);
  // At least the stepover's cusp on the flank; more where the height map's conservatism on the
  // steep flank holds the ball off it (measured 0.25 mm).
  EXPECT_GT(raster.flankScallop, cusp(0.375 / c70) - 0.01);
  EXPECT_LT(raster.flankScallop, 0.4);
  EXPECT_GT(ss.stats.contourPasses, 20u);
  EXPECT_GT(ss.stats.steepCells, 0u);
  // Contours 0.283 mm apart in z, 0.301 mm on the 70° flank: 7.6 µm, plus the fine lattice step.
  EXPECT_LT(ss.flankScallop, 0.02);
  EXPECT_GT(ss.flankScallop, 0.0);  // the tool touched: residual, not air above a gap
  EXPECT_GT(ss.worstGouge, -0.005);
  EXPECT_GT(raster.worstGouge, -0.005);
  // The shallow raster is the same raster: plateau scallop R − √(R² − s²/4) = 13.4 µm.
  EXPECT_NEAR(ss.plateauScallop, raster.plateauScallop, 0.004);
  EXPECT_LT(ss.plateauScallop, 0.02);
}

// Rows run up the ramp (stepover along it): the raster's CL points, a regular XY lattice, are
// 1/cos70° farther apart on the flank than in plan view; the contours are horizontal.
TEST(SteepShallow, RampAlongTheRowsMeetsTheScallopTargetWithoutGouge) {
  const Result ss = planRamp(FinishStrategy::SteepAndShallow, 0);
  EXPECT_LT(ss.flankScallop, 0.02);
  EXPECT_GT(ss.worstGouge, -0.005);
}

// The contours on the mesh (their field and bisection batched through MeshDrop::dropMany /
// belowMany, issue 24) sit where the serial per-point bisection put them: on the low side of the
// analytic crossing of the 70° flank, within its bracket of 1/4096 of an F-grid step (0.0625 mm
// here). The ball's tip over the flank is z0 + (x − x0)·tan α + R/cos α − R while its contact
// x + R·sin α lies on the flank.
TEST(SteepShallow, MeshContoursSitOnTheAnalyticCrossing) {
  const Mesh part =
      heightFieldMesh([](double x, double) { return profile(x); }, 0, kL, 0, kW, 200, 140, 0.0);
  // The ramp's height map, exact at its rays (air beside the part), and a fine lattice of it.
  constexpr double s = 0.125;
  HeightMap map(Vec2d(-2, -2), s, int(24 / s) + 1, int(18 / s) + 1);
  std::vector<uint8_t> mask(map.z.size(), 0);
  for (int j = 0; j < map.ny; ++j)
    for (int i = 0; i < map.nx; ++i) {
      const Vec2d p = map.position(i, j);
      if (p.x() >= 0 && p.x() <= kL && p.y() >= 0 && p.y() <= kW)
        map.at(i, j) = float(profile(p.x()));
      mask[size_t(i) + size_t(map.nx) * j] = p.x() > 5 && p.x() < 13 && p.y() > 3 && p.y() < 11;
    }
  const Cutter ball = Cutter::parse("ball:3");
  const DropKernel kernel = makeDropKernel(ball, s, 16);
  const DropMap fine(guardSteepJumps(map, 2 * s), kernel);
  const MeshDrop mesh(part, ball);
  const double a = 70 * kPi / 180, dz = 0.25;
  constexpr int kStride = 8;
  const double bracket = fine.latticeStep() * kStride / 4096;  // 0.0625 mm / 4096
  ContourTimes times;
  const auto passes = contourPasses(fine, kStride, mask, 0.0, dz, 0.1, Milling::Climb, nullptr,
                                    &mesh, Backend::Cpu, &times);
  EXPECT_GT(passes.size(), 20u);
  EXPECT_GT(times.dropCalls, 12);  // the field, then 12 bisection rounds
  size_t checked = 0;
  double worst = 0;
  for (const auto& pass : passes)
    for (const Vec3d& q : pass) {
      const double contact = q.x() + kR * std::sin(a);
      if (contact < kX0 + 0.1 || contact > kX1 - 0.1 || q.y() < 4 || q.y() > 10) continue;
      const double xStar = kX0 + (q.z() - kZ0 - kR / std::cos(a) + kR) / std::tan(a);
      EXPECT_GE(xStar - q.x(), -1e-9) << "at " << q.transpose();
      EXPECT_LE(xStar - q.x(), bracket + 1e-9) << "at " << q.transpose();
      worst = std::max(worst, std::abs(xStar - q.x()));
      ++checked;
    }
  EXPECT_GT(checked, 200u) << "worst " << worst;
}

TEST(SteepShallow, BadOptionsAreInputErrors) {
  EXPECT_EQ(parseFinishStrategy("raster"), FinishStrategy::Raster);
  EXPECT_EQ(parseFinishStrategy("steep_and_shallow"), FinishStrategy::SteepAndShallow);
  EXPECT_THROW(parseFinishStrategy("waterline"), UsageError);
  const Mesh part = heightFieldMesh([](double x, double) { return profile(x); }, 0, 20, 0, 14,
                                    20, 14, 0.0);
  PlanOptions o;
  o.voxel = 0.5;
  o.finishTool = "ball:3";
  o.stepover = 0.5;
  o.strategy = FinishStrategy::SteepAndShallow;
  o.steepAngleDeg = 95;
  EXPECT_THROW(planMesh(part, o), InputError);
  o.steepAngleDeg = 45;
  o.finishMaxDepth = 1;
  EXPECT_THROW(planMesh(part, o), InputError);
}
