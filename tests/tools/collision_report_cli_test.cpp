// A holder crash drawn in the report: simulate writes the pose of the crash (the tip on the move
// where the tool's axis passes nearest the contact, and the assembly's outline), and `voxcam
// report` renders the stock there with the whole tool translucent (collision_1.png).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "tests/common/files.h"
#include "tests/common/cli.h"

namespace {

namespace fs = std::filesystem;

using ::voxcam::tests::slurp;

using ::voxcam::tests::runVoxcam;

}  // namespace

TEST(CollisionReportCli, HolderCrashIsDrawnAtItsPose) {
  const fs::path dir =
      fs::path(::testing::TempDir()) / ("collision_report_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  // A 6 mm end mill with 20 mm stick-out in an ER32 plunges 22 mm deep: the holder's nose
  // (2 mm below the top) hits at line 3.
  std::ofstream(dir / "p.ngc") << "G21 G90\nG0 X20 Y20 Z10\nG1 Z-22 F300\nG0 Z10\nM2\n";
  const std::string out = (dir / "out").string();
  ASSERT_EQ(runVoxcam("simulate --gcode " + (dir / "p.ngc").string() +
                " --blank box:0,0,-25,40,40,0 --tool "
                "'{\"type\":\"flat\",\"D\":6,\"flute\":15,\"stickout\":20,\"holder\":\"ER32\"}'"
                " --voxel 0.25 --out " + out),
            0);
  const nlohmann::json m = nlohmann::json::parse(slurp(out + "/metrics.json"));
  const auto& ev = m["collisions"]["events"];
  ASSERT_FALSE(ev.empty());
  const nlohmann::json* holder = nullptr;
  for (const auto& e : ev)
    if (!holder && e["class"] == "holder" && e.contains("pose")) holder = &e;
  ASSERT_NE(holder, nullptr) << ev.dump();
  EXPECT_EQ((*holder)["line"], 3);
  // The plunge is vertical: the tip at X20 Y20, somewhere on the way down to Z-22.
  const auto& tip = (*holder)["pose"]["tip"];
  EXPECT_NEAR(tip[0].get<double>(), 20.0, 1e-9);
  EXPECT_NEAR(tip[1].get<double>(), 20.0, 1e-9);
  EXPECT_LE(tip[2].get<double>(), -2.0 + 1e-9);
  // The outline starts at the tip with the cutter's radius and ends at the holder's top.
  const auto& outline = (*holder)["pose"]["outline"];
  EXPECT_DOUBLE_EQ(outline[0][1].get<double>(), 3.0);
  EXPECT_GT(outline.back()[0].get<double>(), 20.0);
  ASSERT_EQ(runVoxcam("report " + out), 0);
  EXPECT_TRUE(fs::exists(out + "/collision_1.png"));
  EXPECT_GT(fs::file_size(out + "/collision_1.png"), 1000u);
  EXPECT_NE(slurp(out + "/report.html").find("collision 1: holder"), std::string::npos);
  fs::remove_all(dir);
}

// The stick-out from a LinuxCNC tool table (--tool-table): G43 H1 takes T1's Z (the gauge length
// from the spindle nose to the tip), so a tool with a holder and no stick-out of its own reaches
// Z less the holder's height (ER32: 68.5 mm) out of it. A 35 mm plunge crashes the holder at
// the tool's default reach and clears it at 40 mm.
TEST(CollisionReportCli, StickoutFromTheToolTablesLengthWithG43H) {
  const fs::path dir =
      fs::path(::testing::TempDir()) / ("tool_table_cli_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "p.ngc") << "G21 G90\nT1 M6\nG43 H1\nG0 X20 Y20 Z10\nG1 Z-35 F300\n"
                                  "G0 Z10\nM2\n";
  std::ofstream(dir / "tool.tbl") << "; LinuxCNC tool table\nT1 P1 D6 Z108.5 ;6 mm end mill\n";
  const std::string base = "simulate --gcode " + (dir / "p.ngc").string() +
                           " --blank box:0,0,-40,40,40,0 --tool "
                           "'T1={\"type\":\"flat\",\"D\":6,\"flute\":15,\"holder\":\"ER32\"}'"
                           " --voxel 0.25 --out ";
  const std::string a = (dir / "a").string(), b = (dir / "b").string();
  ASSERT_EQ(runVoxcam(base + a), 0);
  ASSERT_EQ(runVoxcam(base + b + " --tool-table " + (dir / "tool.tbl").string()), 0);
  const nlohmann::json ma = nlohmann::json::parse(slurp(a + "/metrics.json"));
  const nlohmann::json mb = nlohmann::json::parse(slurp(b + "/metrics.json"));
  EXPECT_GT(ma["collisions"]["by_class"]["holder"].get<int>(), 0) << ma["collisions"].dump();
  EXPECT_EQ(mb["collisions"]["by_class"]["holder"].get<int>(), 0) << mb["collisions"].dump();
  fs::remove_all(dir);
}
