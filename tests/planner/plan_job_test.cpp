// End to end on a generated mesh: voxelize → height maps → roughing (stock lowered) → gouge-free
// finishing → linked Toolpath → G-code. CL points are checked against the mesh itself through
// CGAL (core/mesh_query.h).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/cutter.h"
#include "core/errors.h"
#include "core/mesh_query.h"
#include "planner/plan_job.h"
#include "planner/test_parts.h"

using namespace voxcam;
using namespace voxcam::planner;

namespace {

// A smooth dome (Gaussian, slope ≤ 1.2) and a sinusoidal ripple on a 20 × 16 block.
double dome(double x, double y) {
  const double r2 = (x - 10) * (x - 10) + (y - 8) * (y - 8);
  return 3 + 4 * std::exp(-r2 / 8) + 0.3 * std::sin(x / 1.5) * std::cos(y / 2);
}

std::vector<Vec3d> clPoints(const gcode::Operation& op) {
  std::vector<Vec3d> out;
  for (const auto& p : op.points)
    if (p.kind != gcode::PointKind::Rapid) out.emplace_back(p.p.x(), p.p.y(), p.p.z());
  return out;
}

// Smallest signed distance from the mesh to the cutter's bottom surface at `tip` (sampled).
double meshClearance(const MeshQuery& q, const Cutter& c, const Vec3d& tip) {
  double best = kInf;
  const double R = c.radius();
  for (int ir = 0; ir <= 12; ++ir) {
    const double r = R * ir / 12;
    const int na = ir == 0 ? 1 : 6 * ir;
    for (int ia = 0; ia < na; ++ia) {
      const double a = 2 * kPi * ia / na;
      const Vec3d p = tip + Vec3d(r * std::cos(a), r * std::sin(a), c.heightAt(r));
      best = std::min(best, q.signedDistance(p));
    }
  }
  return best;
}

}  // namespace

TEST(PlanJob, RoughAndFinishAreGougeFreeOnTheMesh) {
  const Mesh m = heightFieldMesh(dome, 0, 20, 0, 16, 100, 80, 0.0);
  PlanOptions o;
  o.voxel = 0.25;
  o.finishTool = "ball:4";
  o.scallop = 0.02;
  o.angleDeg = 0;
  o.roughTool = "flat:6";
  o.stepdown = 2;
  o.roughStepover = 3;
  o.allowance = 0.5;
  o.blank = "box:-1,-1,0,21,17,10";
  o.feed = 1200;
  o.plungeFeed = 200;
  o.spindle = 12000;
  const PlanResult r = planMesh(m, o);
  ASSERT_EQ(r.toolpath.operations.size(), 2u);
  const auto& rough = r.toolpath.operations[0];
  const auto& fin = r.toolpath.operations[1];
  EXPECT_EQ(rough.name, "rough");
  EXPECT_EQ(fin.feed, 1200);
  EXPECT_EQ(fin.plungeFeed, 200);
  EXPECT_EQ(fin.spindle, 12000);
  EXPECT_GT(r.toolpath.safeZ, 10.0);
  EXPECT_NEAR(r.stats.finishInterval, 2 * std::sqrt(2 * 2 * 0.02 - 0.02 * 0.02), 1e-9);

  MeshQuery q(m);
  // Ball finishing: the ball centre stays R away from the mesh (walls: within one ray spacing).
  const Cutter ball = Cutter::parse("ball:4");
  double worst = kInf, worstInner = kInf, air = 0;
  int inner = 0;
  for (const Vec3d& p : clPoints(fin)) {
    const double d = q.signedDistance(p + Vec3d(0, 0, ball.radius())) - ball.radius();
    worst = std::min(worst, d);
    if (p.x() > 2.5 && p.x() < 17.5 && p.y() > 2.5 && p.y() < 13.5) {
      ++inner;
      worstInner = std::min(worstInner, d);
      air = std::max(air, d);
    }
  }
  ASSERT_GT(inner, 500);
  EXPECT_GT(worst, -o.voxel);
  // Away from the block's walls: voxel/64 quantisation (0.004) + trilinear curvature error
  // (≈ v²κ/8 ≤ 0.01) + the ball's sampling term s²/(4R) (0.008): 0.03 at v = s = 0.25 mm.
  EXPECT_GT(worstInner, -0.03);
  EXPECT_LT(air, 0.02);  // the finishing ball touches the mesh

  // Roughing: the flat cutter stays an allowance away from the mesh (minus the sampling bound).
  const Cutter flat = Cutter::parse("flat:6");
  double roughWorst = kInf;
  int n = 0;
  for (const Vec3d& p : clPoints(rough))
    if (n++ % 5 == 0) roughWorst = std::min(roughWorst, meshClearance(q, flat, p));
  EXPECT_GT(roughWorst, o.allowance - o.voxel);
  // Roughing removes stock level by level: its deepest CL is below the first level.
  double minZ = kInf;
  for (const Vec3d& p : clPoints(rough)) minZ = std::min(minZ, p.z());
  EXPECT_LT(minZ, 10 - 2 * 2 + 1e-9);
}

TEST(PlanJob, WritesGcodeAndRefusesBadInput) {
  const Mesh m = heightFieldMesh(dome, 0, 20, 0, 16, 40, 32, 0.0);
  const auto dir = std::filesystem::temp_directory_path() / "voxcam_plan_job_test";
  std::filesystem::create_directories(dir);
  const std::string stl = (dir / "dome.stl").string(), ngc = (dir / "dome.ngc").string();
  saveStl(m, stl);
  PlanOptions o;
  o.partPath = stl;
  o.voxel = 0.4;
  o.finishTool = "bull:6:1";
  o.stepover = 1.5;
  o.milling = Milling::Climb;
  o.outPath = ngc;
  const PlanResult r = planJob(o);
  std::ifstream in(ngc);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  EXPECT_NE(text.find("G1"), std::string::npos);
  EXPECT_GT(r.stats.finishPoints, 100u);
  // One-way climb raster: every row retracts, so rapids at safe Z at least twice per row.
  int safe = 0;
  for (const auto& p : r.toolpath.operations[0].points)
    if (p.kind == gcode::PointKind::Rapid && p.p.z() == r.toolpath.safeZ) ++safe;
  EXPECT_GE(safe, 10);

  PlanOptions bad = o;
  bad.outPath = (dir / "bad.ngc").string();
  bad.finishTool = "ball:-3";
  EXPECT_THROW(planJob(bad), InputError);
  EXPECT_FALSE(std::filesystem::exists(bad.outPath));
  bad = o;
  bad.stepover = 0;
  EXPECT_THROW(planJob(bad), UsageError);
  Mesh open = m;
  open.triangles.pop_back();
  EXPECT_THROW(planMesh(open, o), InputError);
  std::filesystem::remove_all(dir);
}
