// Every bundled scene run end to end with `voxcam run` at a coarse voxel (label e2e): our own
// plans are gouge-free and meet their scallop target, the pocket's unreachable corners are
// reported as uncut, the relief is verified against its own target part, and the gouging demo
// fails naming its lines.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "tests/common/files.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

using ::voxcam::tests::slurp;

fs::path scenes() { return fs::path(VOXCAM_TEST_DATA).parent_path().parent_path() / "scenes"; }

struct SceneRun {
  int code = -1;
  json metrics;
  fs::path dir;
  std::string err;
};

SceneRun runScene(const std::string& name, const std::string& extra) {
  SceneRun r;
  r.dir = fs::path(::testing::TempDir()) / ("scene_e2e_" + name);
  fs::remove_all(r.dir);
  const std::string e = r.dir.string() + ".err";
  const std::string cmd = std::string(VOXCAM_EXE) + " --quiet run " +
                          (scenes() / (name + ".json")).string() + " --out " + r.dir.string() +
                          " " + extra + " >/dev/null 2>" + e;
  const int st = std::system(cmd.c_str());
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  r.err = slurp(e);
  if (fs::exists(r.dir / "metrics.json")) r.metrics = json::parse(slurp(r.dir / "metrics.json"));
  return r;
}

double at(const json& m, const char* a, const char* b) { return m.at(a).at(b).get<double>(); }

// A plan of ours: exit 0, no gouge beyond the spec, the report written.
void expectOwnPlanPasses(const SceneRun& r) {
  ASSERT_EQ(r.code, 0) << r.err << r.metrics.dump(1).substr(0, 3000);
  EXPECT_EQ(r.metrics.at("verdict"), "pass");
  EXPECT_LE(at(r.metrics, "gouge", "max_depth_mm"), 0.02);
  EXPECT_TRUE(fs::exists(r.dir / "junit.xml"));
  EXPECT_TRUE(fs::exists(r.dir / "report.html"));
}

}  // namespace

namespace {

// deviation.bin (simulator/verify_job.h): "VXDEV1\0\0", uint64 count, then per sample
// x y z nx ny nz deviation (float32) and a source line (int32).
struct Sample {
  float p[3], n[3], dev;
  int32_t line;
};
std::vector<Sample> readDeviation(const fs::path& file) {
  std::ifstream f(file, std::ios::binary);
  char magic[8];
  uint64_t count = 0;
  f.read(magic, 8);
  f.read(reinterpret_cast<char*>(&count), 8);
  EXPECT_EQ(std::string(magic, 6), "VXDEV1");
  std::vector<Sample> out(count);
  for (auto& s : out) {
    f.read(reinterpret_cast<char*>(s.p), 12);
    f.read(reinterpret_cast<char*>(s.n), 12);
    f.read(reinterpret_cast<char*>(&s.dev), 4);
    f.read(reinterpret_cast<char*>(&s.line), 4);
  }
  EXPECT_TRUE(f.good());
  return out;
}

}  // namespace

TEST(ScenesE2e, HemispherePlateMeetsItsScallopTarget) {
  const SceneRun r = runScene("hemisphere_plate", "--voxel 0.2");
  expectOwnPlanPasses(r);
  // On the plate (z = 10, away from the hemisphere's base and the outer edges) the 4 mm ball's
  // raster at the planner's interval for a 0.01 mm target leaves R − √(R² − s²/4) = 0.01 mm.
  const double u = r.metrics.at("uncertainty_mm").get<double>();
  double worst = -1;
  size_t n = 0;
  for (const Sample& s : readDeviation(r.dir / "deviation.bin")) {
    const double dx = s.p[0] - 30, dy = s.p[1] - 30;
    if (std::abs(s.p[2] - 10) > 1e-3 || s.n[2] < 0.99 || std::hypot(dx, dy) < 26 || s.p[0] < 3 ||
        s.p[0] > 57 || s.p[1] < 3 || s.p[1] > 57)
      continue;
    worst = std::max(worst, double(s.dev));
    ++n;
  }
  EXPECT_GT(n, 1000u);
  EXPECT_NEAR(worst, 0.01, std::max(0.001, u));
}

TEST(ScenesE2e, FreeformMold) {
  expectOwnPlanPasses(runScene("freeform_mold", "--voxel 0.4"));
}

TEST(ScenesE2e, CompoundPart) {
  // The creases between patches: convex ridges between the rays are re-dropped on the mesh
  // (planner/mesh_drop.h), so the finishing ball stays within the scene's max_gouge (was ~50 µm
  // at 0.4 mm plan voxels before). Steep-and-shallow finishing (planner/steep_shallow.h) keeps
  // the cylinder's and sphere's flanks within the scallop spec (the raster alone: 0.33 mm there);
  // the concave corners at their feet, narrower than the 3 mm ball, are uncut, not scallop.
  const SceneRun r = runScene("compound", "--voxel 0.4 --no-render");
  ASSERT_EQ(r.code, 0) << r.err << r.metrics.dump(1).substr(0, 3000);
  EXPECT_EQ(r.metrics.at("verdict"), "pass");
  EXPECT_LE(at(r.metrics, "gouge", "max_depth_mm"), 0.02);
  EXPECT_LE(at(r.metrics, "scallop", "max_mm"), 0.05);
  EXPECT_LE(at(r.metrics, "scallop", "p95_mm"), 0.015);  // measured 8.4 µm
  EXPECT_GT(at(r.metrics, "uncut", "area_mm2"), 100.0);  // the corners: measured 661 mm²
  for (const auto& w : r.metrics["gouge"]["worst"]) EXPECT_FALSE(w["lines"].empty());
}

TEST(ScenesE2e, PocketCornersAreUncutNotScallop) {
  const SceneRun r = runScene("pocket", "--voxel 0.25");
  expectOwnPlanPasses(r);
  // Four sharp corners a 6 mm flat cannot reach: each leaves 3²·(1 − π/4) ≈ 1.93 mm² in plan view
  // on an 8 mm wall, reported as uncut area, and not as scallop.
  EXPECT_GT(at(r.metrics, "uncut", "area_mm2"), 1.0);
  EXPECT_GT(at(r.metrics, "uncut", "max_mm"), 0.5);
  EXPECT_LT(at(r.metrics, "scallop", "max_mm"), 0.05);
}

TEST(ScenesE2e, CylindricalReliefExactWrapIsGougeFree) {
  const SceneRun r = runScene("relief_cylinder_exact", "--voxel 0.1 --no-render");
  ASSERT_EQ(r.code, 0) << r.err;
  // Gouge-free: measured 0.24 µm (was 15.5 µm before the exact drop on the part mesh), under the
  // verify uncertainty of 0.0207 voxel (2.07 µm at 0.1 mm).
  EXPECT_LE(at(r.metrics, "gouge", "max_depth_mm"), 0.003);
}

TEST(ScenesE2e, CylindricalReliefOnePixelStepsIsGougeFree) {
  // The hard case for the exact wrap: walls one pixel wide (measured 31.1 µm before the exact
  // drop and move check, 0.54 µm after).
  const SceneRun r = runScene("relief_cylinder_steps", "--voxel 0.1 --no-render");
  ASSERT_TRUE(r.code == 0 || r.code == 1) << r.err;
  EXPECT_LE(at(r.metrics, "gouge", "max_depth_mm"), 0.003);
}

TEST(ScenesE2e, CylindricalReliefPaperWrapIsMeasured) {
  const SceneRun r = runScene("relief_cylinder_paper", "--voxel 0.1 --no-render");
  ASSERT_TRUE(r.code == 0 || r.code == 1) << r.err;
  EXPECT_TRUE(r.metrics.contains("gouge"));
}

TEST(ScenesE2e, GougeDemoFailsAndNamesItsLines) {
  const SceneRun r = runScene("gouge_demo", "");
  ASSERT_EQ(r.code, 1) << r.err;
  EXPECT_EQ(r.metrics.at("verdict"), "fail");
  // The 0.2 mm pass (lines 20-22) is the worst, the 20 um plunge (line 17) is found too.
  EXPECT_NEAR(at(r.metrics, "gouge", "max_depth_mm"), 0.2, 0.01);
  std::set<int> lines;
  for (const auto& w : r.metrics["gouge"]["worst"])
    for (const auto& l : w["lines"]) lines.insert(l.get<int>());
  EXPECT_TRUE(lines.count(17)) << r.metrics["gouge"].dump();
  EXPECT_TRUE(lines.count(20) || lines.count(21) || lines.count(22)) << r.metrics["gouge"].dump();
  bool junitFails = slurp(r.dir / "junit.xml").find("<failure") != std::string::npos;
  EXPECT_TRUE(junitFails);
}

TEST(ScenesE2e, BadSceneIsExit2WithTheKeyPath) {
  const fs::path bad = fs::path(::testing::TempDir()) / "scene_e2e_bad.json";
  std::ofstream(bad) << R"({"part": {"generate": "plate"}, "blank": "box:0,0,0,40,30,11",
    "tools": {"T1": "flat:6"}, "operations": [{"type": "finish", "tool": "T1", "stepovr": 2}],
    "simulation": {"voxel": 0.5}})";
  const fs::path out = fs::path(::testing::TempDir()) / "scene_e2e_bad_out";
  const std::string e = out.string() + ".err";
  const int st = std::system((std::string(VOXCAM_EXE) + " run " + bad.string() + " --out " +
                              out.string() + " >/dev/null 2>" + e)
                                 .c_str());
  EXPECT_EQ(WEXITSTATUS(st), 2);
  EXPECT_NE(slurp(e).find("operations[0].stepovr: unknown key"), std::string::npos) << slurp(e);
  EXPECT_FALSE(fs::exists(out / "metrics.json"));
}
