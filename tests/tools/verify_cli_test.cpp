// `voxcam verify` end to end on a tiny case: pass -> exit 0, planted gouge -> exit 1 with the
// plunge's line in metrics.json, bad spec key -> exit 2 with one error line and no metrics.json.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "core/mesh.h"
#include "planner/test_parts.h"

namespace {

namespace fs = std::filesystem;

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

int run(const std::string& args, std::string* err = nullptr) {
  const std::string e = ::testing::TempDir() + "verify_cli_" + std::to_string(getpid()) + ".err";
  const int st =
      std::system((std::string(VOXCAM_EXE) + " --quiet " + args + " >/dev/null 2>" + e).c_str());
  if (err) *err = slurp(e);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

struct Case {
  fs::path dir;
  std::string part, prog, spec;
  Case() {
    dir = fs::path(::testing::TempDir()) / ("verify_cli_" + std::to_string(getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    part = (dir / "part.stl").string();
    voxcam::Aabb b;
    b.extend(voxcam::Vec3d(0, 0, -1));
    b.extend(voxcam::Vec3d(4, 4, 0));
    voxcam::saveStl(voxcam::planner::boxMesh(b), part);
    spec = (dir / "spec.json").string();
    std::ofstream(spec)
        << R"({"max_gouge_mm": 0.005, "max_scallop_mm": 0.02, "max_residual_mm": 0.35, "ignore_uncut": true})";
  }
  ~Case() { fs::remove_all(dir); }
  // Ball 2 over the plate at stepover 0.25; with `plunge` a 25 µm plunge on line 2 + 4·20 + 2.
  std::string program(bool plunge) {
    std::string g = "G21 G90 G17\nG0 Z2\n";
    for (int k = -1; k <= 18; ++k)
      g += "G0 X-2 Y" + std::to_string(0.25 * k) + "\nG1 Z0 F800\nG1 X6\nG0 Z2\n";
    if (plunge) g += "G0 X2 Y2\nG1 Z-0.025\nG0 Z2\n";
    g += "M30\n";
    const std::string p = (dir / (plunge ? "gouge.ngc" : "ok.ngc")).string();
    std::ofstream(p) << g;
    return p;
  }
  std::string args(const std::string& g, const std::string& specPath, const std::string& out) {
    return "verify --gcode " + g + " --part " + part +
           " --blank box:0,0,-1,4,4,0.3 --tool ball:2 "
           "--voxel 0.1 --spec " +
           specPath + " --no-render --out " + out;
  }
};

TEST(VerifyCli, PassGougeAndBadSpec) {
  Case c;
  std::string err;
  const std::string ok = (c.dir / "ok").string();
  EXPECT_EQ(run(c.args(c.program(false), c.spec, ok), &err), 0) << err;
  const nlohmann::json m = nlohmann::json::parse(slurp(ok + "/metrics.json"));
  EXPECT_EQ(m["verdict"], "pass");
  EXPECT_TRUE(fs::exists(ok + "/junit.xml"));

  const std::string bad = (c.dir / "bad").string();
  EXPECT_EQ(run(c.args(c.program(true), c.spec, bad), &err), 1) << err;
  const nlohmann::json g = nlohmann::json::parse(slurp(bad + "/metrics.json"));
  EXPECT_EQ(g["verdict"], "fail");
  ASSERT_GE(g["gouge"]["worst"].size(), 1u);
  EXPECT_EQ(g["gouge"]["worst"][0]["lines"][0].get<int>(), 2 + 4 * 20 + 2) << g["gouge"].dump();
  EXPECT_NEAR(g["gouge"]["max_depth_mm"].get<double>(), 0.025, 0.002);
  EXPECT_NE(slurp(bad + "/junit.xml").find("<failure"), std::string::npos);

  const std::string badSpec = (c.dir / "typo.json").string();
  std::ofstream(badSpec) << R"({"max_gouge": 0.005})";
  const std::string typo = (c.dir / "typo").string();
  EXPECT_EQ(run(c.args(c.program(false), badSpec, typo), &err), 2);
  EXPECT_EQ(err.rfind("voxcam: error: ", 0), 0u) << err;
  EXPECT_NE(err.find("max_gouge"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_FALSE(fs::exists(typo + "/metrics.json"));
}

}  // namespace
