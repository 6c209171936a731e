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

namespace {

namespace fs = std::filesystem;

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

int run(const std::string& args) {
  const int st = std::system((std::string(VOXCAM_EXE) + " --quiet " + args +
                              " >/dev/null 2>&1").c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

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
  ASSERT_EQ(run("simulate --gcode " + (dir / "p.ngc").string() +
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
  ASSERT_EQ(run("report " + out), 0);
  EXPECT_TRUE(fs::exists(out + "/collision_1.png"));
  EXPECT_GT(fs::file_size(out + "/collision_1.png"), 1000u);
  EXPECT_NE(slurp(out + "/report.html").find("collision 1: holder"), std::string::npos);
  fs::remove_all(dir);
}
