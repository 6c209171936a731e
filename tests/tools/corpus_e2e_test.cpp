// Real posted programs from ../shared/corpus/gcode replayed with `voxcam simulate` on blanks that
// cover their cutting moves (bundled scene 7 of issue 9): the inch flower-mold 3D raster, the
// three-tool G55 pocketing job with its CAMotics tool table, and a Fusion 4-axis program. Each
// must simulate to the end with removed volume, cycle time and findings in metrics.json. Skips
// when the corpus is absent (it is never copied into the repository).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "tests/common/files.h"
#include "tests/common/cli.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

using ::voxcam::tests::slurp;

using ::voxcam::tests::runVoxcam;

fs::path corpus(const std::string& name) { return fs::path(VOXCAM_CORPUS) / "gcode" / name; }

fs::path outDir(const std::string& name) {
  const fs::path d = fs::path(::testing::TempDir()) / ("corpus_e2e_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// Box of the feed moves' end points (mm), from `voxcam gcode moves`.
struct Box {
  double lo[4] = {1e300, 1e300, 1e300, 1e300}, hi[4] = {-1e300, -1e300, -1e300, -1e300};
  double rMax = 0;  // largest distance of a feed end point from the X axis
};

Box feedBox(const fs::path& program, const std::string& units, const fs::path& dir) {
  const fs::path jl = dir / "moves.jsonl";
  std::string err;
  EXPECT_EQ(runVoxcam("gcode moves " + program.string() + " --units-in " + units + " --jsonl " +
                    jl.string(),
                &err),
            0)
      << err;
  Box b;
  std::ifstream f(jl);
  for (std::string line; std::getline(f, line);) {
    const json m = json::parse(line);
    if (m["kind"] == "rapid") continue;
    const auto& t = m["to"];
    for (int k = 0; k < 4; ++k) {
      b.lo[k] = std::min(b.lo[k], t[k].get<double>());
      b.hi[k] = std::max(b.hi[k], t[k].get<double>());
    }
    b.rMax = std::max(b.rMax, std::hypot(t[1].get<double>(), t[2].get<double>()));
  }
  return b;
}

json simulate(const std::string& name, const std::string& args) {
  const fs::path d = outDir(name);
  std::string err;
  EXPECT_EQ(runVoxcam("simulate " + args + " --out " + d.string(), &err), 0) << err;
  return json::parse(slurp(d / "metrics.json"));
}

void expectSane(const json& m) {
  EXPECT_GT(m.at("moves").get<int>(), 100);
  EXPECT_GT(m.at("removed_volume_mm3").get<double>(), 0);
  EXPECT_GT(m.at("cycle_time_s").get<double>(), 0);
  EXPECT_TRUE(m.contains("findings"));
}

}  // namespace

TEST(CorpusE2e, FlowerMoldInchRaster) {
  const fs::path p = corpus("unknowncam_flower_mold_3d_inch.nc");
  if (!fs::exists(p)) GTEST_SKIP() << "corpus absent: " << p;
  const fs::path d = outDir("flower_moves");
  const Box b = feedBox(p, "inch", d);
  ASSERT_LT(b.lo[2], b.hi[2]);
  // Stock from the cut region's box, its top 1 mm above the highest feed point.
  char blank[256];
  std::snprintf(blank, sizeof blank, "box:%.3f,%.3f,%.3f,%.3f,%.3f,%.3f", b.lo[0] - 1, b.lo[1] - 1,
                b.lo[2] - 1, b.hi[0] + 1, b.hi[1] + 1, b.hi[2] + 1);
  // A 1/8 in ball: the program has no tool comment.
  const json m = simulate("flower", "--gcode " + p.string() + " --units-in inch --tool ball:3.175 " +
                                        "--blank " + blank + " --voxel 0.4");
  expectSane(m);
  EXPECT_GT(m["cycle_time_s"].get<double>(), 600);  // a long 3D raster
}

TEST(CorpusE2e, ThreeToolG55PocketingWithCamoticsToolTable) {
  const fs::path p = corpus("unknowncam_botomata_bottom_3tools_G55.nc");
  const fs::path tt = corpus("unknowncam_botomata_bottom_3tools_G55.camotics.json");
  if (!fs::exists(p) || !fs::exists(tt)) GTEST_SKIP() << "corpus absent";
  // Tools and workpiece from the CAMotics project file (inch diameters, mm bounds).
  const json cam = json::parse(slurp(tt));
  std::string tools;
  for (const auto& [num, t] : cam["tools"].items()) {
    const double scale = t["units"] == "imperial" ? 25.4 : 1.0;
    char spec[96];
    std::snprintf(spec, sizeof spec, " --tool T%s=flat:%.4f:@%.2f", num.c_str(),
                  t["diameter"].get<double>() * scale, t["length"].get<double>() * scale);
    tools += spec;
  }
  const auto& lo = cam["workpiece"]["bounds"]["min"];
  const auto& hi = cam["workpiece"]["bounds"]["max"];
  char blank[256];
  std::snprintf(blank, sizeof blank, "box:%.4f,%.4f,%.4f,%.4f,%.4f,%.4f", lo[0].get<double>(),
                lo[1].get<double>(), lo[2].get<double>(), hi[0].get<double>(), hi[1].get<double>(),
                hi[2].get<double>());
  const json m = simulate("botomata", "--gcode " + p.string() + tools + " --blank " + blank +
                                          " --voxel 0.5");
  expectSane(m);
  // Three tools cut: the cycle-time breakdown names each.
  ASSERT_TRUE(m["cycle_time"].contains("per_tool_s"));
  EXPECT_EQ(m["cycle_time"]["per_tool_s"].size(), 3u);
}

TEST(CorpusE2e, Fusion4AxisSpiralFlutes) {
  const fs::path p = corpus("fusion_4axis_4006_spiral_flutes.nc");
  if (!fs::exists(p)) GTEST_SKIP() << "corpus absent: " << p;
  const fs::path d = outDir("fusion4_moves");
  const Box b = feedBox(p, "mm", d);
  ASSERT_GT(b.hi[3] - b.lo[3], 90);  // it turns A
  // A cylinder about X reaching 1 mm above the outermost cutting point.
  char blank[128];
  std::snprintf(blank, sizeof blank, "cyl:%.3f,%.3f,%.3f", b.lo[0] - 2, b.hi[0] + 2, b.rMax + 1);
  // The header's tool: T2 D=6 flat end mill.
  const json m = simulate("fusion4", "--gcode " + p.string() + " --blank " + blank + " --voxel 0.6");
  expectSane(m);
}
