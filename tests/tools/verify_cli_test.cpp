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
#include "tests/common/files.h"
#include "tests/common/cli.h"

namespace {

namespace fs = std::filesystem;

using ::voxcam::tests::slurp;

using ::voxcam::tests::runVoxcam;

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
  EXPECT_EQ(runVoxcam(c.args(c.program(false), c.spec, ok), &err), 0) << err;
  const nlohmann::json m = nlohmann::json::parse(slurp(ok + "/metrics.json"));
  EXPECT_EQ(m["verdict"], "pass");
  EXPECT_TRUE(fs::exists(ok + "/junit.xml"));

  const std::string bad = (c.dir / "bad").string();
  EXPECT_EQ(runVoxcam(c.args(c.program(true), c.spec, bad), &err), 1) << err;
  const nlohmann::json g = nlohmann::json::parse(slurp(bad + "/metrics.json"));
  EXPECT_EQ(g["verdict"], "fail");
  ASSERT_GE(g["gouge"]["worst"].size(), 1u);
  EXPECT_EQ(g["gouge"]["worst"][0]["lines"][0].get<int>(), 2 + 4 * 20 + 2) << g["gouge"].dump();
  EXPECT_NEAR(g["gouge"]["max_depth_mm"].get<double>(), 0.025, 0.002);
  EXPECT_NE(slurp(bad + "/junit.xml").find("<failure"), std::string::npos);

  const std::string badSpec = (c.dir / "typo.json").string();
  std::ofstream(badSpec) << R"({"max_gouge": 0.005})";
  const std::string typo = (c.dir / "typo").string();
  EXPECT_EQ(runVoxcam(c.args(c.program(false), badSpec, typo), &err), 2);
  EXPECT_EQ(err.rfind("voxcam: error: ", 0), 0u) << err;
  EXPECT_NE(err.find("max_gouge"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_FALSE(fs::exists(typo + "/metrics.json"));
}

// Issue 23 item 3: a part exported as an open surface (the plate's top alone, z = 0 over 4 × 4)
// is the solid below it, measured as the closed plate is: the same verdict and deviations within
// the measurement's uncertainty, and the planted 25 µm plunge found at its line.
TEST(VerifyCli, OpenSurfacePartIsTheSolidBelowIt) {
  Case c;
  voxcam::Mesh top;
  top.vertices = {{0, 0, 0}, {4, 0, 0}, {4, 4, 0}, {0, 4, 0}};
  top.triangles = {{0, 1, 2}, {0, 2, 3}};
  const std::string surf = (c.dir / "top.stl").string();
  voxcam::saveStl(top, surf);
  std::string err;
  const std::string solid = (c.dir / "solid").string(), asSurface = (c.dir / "surf").string();
  ASSERT_EQ(runVoxcam(c.args(c.program(false), c.spec, solid), &err), 0) << err;
  std::string a = c.args(c.program(false), c.spec, asSurface);
  a.replace(a.find("--part "), 7, "--part-surface ");
  a.replace(a.find(c.part), c.part.size(), surf);
  ASSERT_EQ(runVoxcam(a, &err), 0) << err;
  const nlohmann::json ms = nlohmann::json::parse(slurp(solid + "/metrics.json"));
  const nlohmann::json mf = nlohmann::json::parse(slurp(asSurface + "/metrics.json"));
  EXPECT_TRUE(mf["inputs"]["part_surface"].get<bool>());
  EXPECT_FALSE(ms["inputs"]["part_surface"].get<bool>());
  const double u = mf["uncertainty_mm"].get<double>();
  EXPECT_NEAR(mf["residual"]["max_mm"].get<double>(), ms["residual"]["max_mm"].get<double>(),
              2 * u);
  EXPECT_NEAR(mf["scallop"]["max_mm"].get<double>(), ms["scallop"]["max_mm"].get<double>(), 2 * u);
  EXPECT_LE(mf["gouge"]["max_depth_mm"].get<double>(), u);

  // Detected without the flag (a notice unless --quiet), and the plunge fails it at its line.
  const std::string bad = (c.dir / "bad").string();
  std::string b = c.args(c.program(true), c.spec, bad);
  b.replace(b.find(c.part), c.part.size(), surf);
  EXPECT_EQ(runVoxcam(b, &err), 1) << err;
  const nlohmann::json g = nlohmann::json::parse(slurp(bad + "/metrics.json"));
  EXPECT_TRUE(g["inputs"]["part_surface"].get<bool>());
  ASSERT_GE(g["gouge"]["worst"].size(), 1u);
  EXPECT_EQ(g["gouge"]["worst"][0]["lines"][0].get<int>(), 2 + 4 * 20 + 2);
  EXPECT_NEAR(g["gouge"]["max_depth_mm"].get<double>(), 0.025, 0.002);

  // `plan` takes the open surface the same way (the solid below it).
  const std::string planned = (c.dir / "planned.ngc").string();
  EXPECT_EQ(runVoxcam("plan --part " + surf + " --voxel 0.1 --finish ball:2 --stepover 0.5 -o " + planned,
                &err),
            0)
      << err;
  EXPECT_TRUE(fs::exists(planned));

  // An open mesh that is no height field (the plate's top plus one side wall) is refused.
  voxcam::Mesh wall = top;
  wall.vertices.push_back({0, 0, -1});
  wall.vertices.push_back({4, 0, -1});
  wall.triangles.push_back({0, 4, 1});
  wall.triangles.push_back({1, 4, 5});
  const std::string wallPath = (c.dir / "wall.stl").string();
  voxcam::saveStl(wall, wallPath);
  std::string w = c.args(c.program(false), c.spec, (c.dir / "wall").string());
  w.replace(w.find(c.part), c.part.size(), wallPath);
  EXPECT_EQ(runVoxcam(w, &err), 2);
  EXPECT_NE(err.find("not a closed outward-oriented solid"), std::string::npos) << err;
  EXPECT_NE(err.find("vertical"), std::string::npos) << err;
}

// Issue 23 item 5: `simulate --blank auto` builds the stock from the cutting extents (reported in
// metrics.json), or from the stock a post wrote in the header.
TEST(SimulateCli, BlankAutoFromTheToolpathOrTheHeader) {
  Case c;
  const std::string prog = (c.dir / "slot.ngc").string();
  std::ofstream(prog) << "G21 G90\nG0 Z5\nG0 X5 Y10\nG0 Z0\nG1 Z-2 F200\nG1 X40\nG0 Z5\nM2\n";
  std::string err;
  const std::string out = (c.dir / "auto").string();
  ASSERT_EQ(
      runVoxcam("simulate --gcode " + prog + " --blank auto --tool flat:6 --voxel 0.25 --out " + out,
          &err),
      0)
      << err;
  const nlohmann::json m = nlohmann::json::parse(slurp(out + "/metrics.json"));
  EXPECT_EQ(m["blank"]["source"], "toolpath");
  EXPECT_EQ(m["blank"]["spec"], "box:1,6,-3,44,14,0");
  EXPECT_EQ(m["blank"]["entry_line"].get<int>(), 5);
  // The slot 35 × 6 × 2 plus the tool's half disc at each end: 420 + π·9·2 mm³ (voxel error).
  EXPECT_NEAR(m["removed_volume_mm3"].get<double>(), 35 * 6 * 2 + 3.14159265 * 9 * 2, 8.0);

  const std::string hdr = (c.dir / "hdr.ngc").string();
  std::ofstream(hdr) << "(Material Thickness: 10mm)\n(Material length: 50mm X width: 20mm)\n"
                        "G21 G90\nG0 Z5\nG0 X5 Y10\nG0 Z0\nG1 Z-2 F200\nG1 X40\nG0 Z5\nM2\n";
  const std::string out2 = (c.dir / "hdr").string();
  ASSERT_EQ(
      runVoxcam("simulate --gcode " + hdr + " --blank auto --tool flat:6 --voxel 0.25 --out " + out2,
          &err),
      0)
      << err;
  const nlohmann::json h = nlohmann::json::parse(slurp(out2 + "/metrics.json"));
  EXPECT_EQ(h["blank"]["source"], "header");
  EXPECT_EQ(h["blank"]["spec"], "box:0,0,-10,50,20,0");
}

// Issue 20: a holder crash fails verify with the line named (collisions block, one JUnit testcase
// per class); the same program with a long enough stick-out passes; simulate writes the block too,
// a fixture hit is counted, and a library tool gets its holder.
TEST(VerifyCli, HolderCrashFailsWithItsLine) {
  Case c;
  const std::string prog = (c.dir / "deep.ngc").string();
  // A 1 mm hole down to the part's top (z = 0) on line 4 through a 3 mm allowance.
  std::ofstream(prog) << "G21 G90\nG0 Z5\nG0 X2 Y2\nG1 Z0 F200\nG0 Z5\nM2\n";
  const std::string spec = (c.dir / "loose.json").string();
  std::ofstream(spec)
      << R"({"max_gouge_mm": 0.005, "max_scallop_mm": 10, "max_residual_mm": 10, "ignore_uncut": true})";
  const std::string blank = " --blank box:0,0,-1,4,4,3 ";
  auto args = [&](const std::string& tool, const std::string& out, const std::string& extra) {
    return "verify --gcode " + prog + " --part " + c.part + blank + "--tool '" + tool +
           "' --voxel 0.1 --spec " + spec + " --no-render --out " + out + " " + extra;
  };
  std::string err;
  const std::string crash = (c.dir / "crash").string();
  const std::string shortTool =
      R"({"type": "flat", "D": 1, "flute": 2.5, "stickout": 2.8, "holder": [{"h": 10, "d": 3}]})";
  EXPECT_EQ(runVoxcam(args(shortTool, crash, ""), &err), 1) << err;
  const nlohmann::json m = nlohmann::json::parse(slurp(crash + "/metrics.json"));
  EXPECT_EQ(m["verdict"], "fail");
  const nlohmann::json* holder = nullptr;
  for (const auto& e : m["collisions"]["events"])
    if (e["class"] == "holder" && !holder) holder = &e;
  ASSERT_NE(holder, nullptr) << m["collisions"].dump();
  EXPECT_EQ((*holder)["line"], 4);
  // The tip at 0 with 2.8 of stick-out: the nose 0.2 under the blank's top.
  EXPECT_NEAR((*holder)["depth_mm"].get<double>(), 0.2, 0.01);
  EXPECT_NEAR(m["collisions"]["needed_stickout_mm"]["T0"].get<double>(), 3.0, 0.01);
  const std::string junit = slurp(crash + "/junit.xml");
  for (const char* k : {"holder", "spindle", "shank", "neck", "rapid", "fixture", "travel"})
    EXPECT_NE(junit.find(std::string("name=\"collisions.") + k + "\""), std::string::npos) << k;
  EXPECT_NE(junit.find("holder collision"), std::string::npos) << junit;

  const std::string ok = (c.dir / "long").string();
  const std::string longTool =
      R"({"type": "flat", "D": 1, "flute": 3.2, "stickout": 3.5, "holder": [{"h": 10, "d": 3}]})";
  EXPECT_EQ(runVoxcam(args(longTool, ok, "--holder-clearance 0.2"), &err), 0) << err;
  const nlohmann::json k = nlohmann::json::parse(slurp(ok + "/metrics.json"));
  EXPECT_EQ(k["collisions"]["count"], 0) << k["collisions"].dump();
  EXPECT_NEAR(k["collisions"]["min_clearance_mm"]["T0"]["holder"].get<double>(), 0.5, 0.01);
  // Below the clearance asked for: the check fails.
  EXPECT_EQ(runVoxcam(args(longTool, (c.dir / "tight").string(), "--holder-clearance 0.6"), &err), 1);

  // simulate: the block is always there; a clamp above the hole is hit going down and up.
  const std::string sim = (c.dir / "sim").string();
  ASSERT_EQ(runVoxcam("simulate --gcode " + prog + blank + "--tool flat:1 --voxel 0.1 --out " + sim +
                    " --fixture box:1.5,1.5,3.5,2.5,2.5,4",
                &err),
            0)
      << err;
  const nlohmann::json sm = nlohmann::json::parse(slurp(sim + "/metrics.json"));
  EXPECT_EQ(sm["collisions"]["by_class"]["fixture"], 2) << sm["collisions"].dump();
  EXPECT_EQ(sm["collisions"]["events"][0]["line"], 4);

  // A Fusion library tool with its holder.
  const std::string lib = (c.dir / "lib.json").string();
  std::ofstream(lib) << R"({"data": [{"type": "flat end mill", "geometry": {"DC": 1, "LCF": 2.5,
      "LB": 2.8}, "holder": {"segments": [{"height": 10, "lower-diameter": 3,
      "upper-diameter": 3}]}, "post-process": {"number": 0}}]})";
  const std::string viaLib = (c.dir / "lib").string();
  ASSERT_EQ(runVoxcam("simulate --gcode " + prog + blank + "--tool-library " + lib +
                    " --voxel 0.1 --out " + viaLib,
                &err),
            0)
      << err;
  const nlohmann::json lm = nlohmann::json::parse(slurp(viaLib + "/metrics.json"));
  EXPECT_GE(lm["collisions"]["by_class"]["holder"].get<int>(), 1);

  // No stick-out given: the G43.1 length (12.8) less the holder's 10 mm gives 2.8: the crash.
  const std::string g43 = (c.dir / "g43.ngc").string();
  std::ofstream(g43) << "G21 G90\nG43.1 Z12.8\nG0 Z5\nG0 X2 Y2\nG1 Z0 F200\nG0 Z5\nM2\n";
  const std::string viaG43 = (c.dir / "g43").string();
  ASSERT_EQ(
      runVoxcam("simulate --gcode " + g43 + blank +
              R"(--tool '{"type": "flat", "D": 1, "flute": 2.5, "holder": [{"h": 10, "d": 3}]}')" +
              " --voxel 0.1 --out " + viaG43,
          &err),
      0)
      << err;
  const nlohmann::json gm = nlohmann::json::parse(slurp(viaG43 + "/metrics.json"));
  ASSERT_GE(gm["collisions"]["by_class"]["holder"].get<int>(), 1) << gm["collisions"].dump();
  EXPECT_EQ(gm["collisions"]["events"][0]["line"], 5);
  EXPECT_NEAR(gm["collisions"]["events"][0]["depth_mm"].get<double>(), 0.2, 0.01);
}

}  // namespace
