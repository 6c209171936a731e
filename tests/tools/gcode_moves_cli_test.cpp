// `voxcam gcode moves`: JSON lines of INTERFACES.md, exit 2 and no moves file on a bad program.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/common/cli.h"
#include "tests/common/temp_dir.h"

namespace fs = std::filesystem;

namespace {

using ::voxcam::tests::TempDir;

// Without --quiet (`gcode moves` prints nothing else); its stdout and stderr dropped.
int runVoxcam(const std::string& args) { return ::voxcam::tests::runVoxcam(args, nullptr, false); }

}  // namespace

TEST(GcodeMovesCli, WritesJsonLines) {
  TempDir d;
  const fs::path prog = d.path / "p.ngc", out = d.path / "p.jsonl";
  std::ofstream(prog) << "G20 G90\nT3 M6\nG0 X1 Y0 Z0.5\nG1 Z0 F10\nG3 X-1 Y0 I-1 J0\nM2\n";
  ASSERT_EQ(runVoxcam("gcode moves " + prog.string() + " --jsonl " + out.string()), 0);
  std::ifstream in(out);
  std::string line;
  std::vector<nlohmann::json> moves;
  while (std::getline(in, line)) moves.push_back(nlohmann::json::parse(line));
  ASSERT_EQ(moves.size(), 3u);
  EXPECT_EQ(moves[0]["line"], 3);
  EXPECT_EQ(moves[0]["kind"], "rapid");
  EXPECT_NEAR(moves[0]["to"][0].get<double>(), 25.4, 1e-9);
  EXPECT_NEAR(moves[0]["to"][2].get<double>(), 12.7, 1e-9);
  EXPECT_EQ(moves[0]["tool"], 3);
  EXPECT_FALSE(moves[0].contains("center"));
  EXPECT_NEAR(moves[1]["feed"].get<double>(), 254.0, 1e-9);
  EXPECT_EQ(moves[2]["kind"], "arc");
  EXPECT_EQ(moves[2]["dir"], "ccw");
  EXPECT_EQ(moves[2]["plane"], "xy");
  EXPECT_EQ(moves[2]["turns"], 0);
  EXPECT_NEAR(moves[2]["center"][0].get<double>(), 0.0, 1e-9);
  EXPECT_NEAR(moves[2]["to"][0].get<double>(), -25.4, 1e-9);
}

TEST(GcodeMovesCli, UnitsInAndErrors) {
  TempDir d;
  const fs::path prog = d.path / "e.ngc", out = d.path / "e.jsonl";
  std::ofstream(prog) << "G0 X1\nM2\n";
  ASSERT_EQ(runVoxcam("gcode moves " + prog.string() + " --units-in inch --jsonl " + out.string()),
            0);
  std::ifstream in(out);
  std::string line;
  std::getline(in, line);
  EXPECT_NEAR(nlohmann::json::parse(line)["to"][0].get<double>(), 25.4, 1e-9);
  const fs::path bad = d.path / "bad.ngc", badOut = d.path / "bad.jsonl";
  std::ofstream(bad) << "G0 X1\nG12.7 X2\nM2\n";
  EXPECT_EQ(runVoxcam("gcode moves " + bad.string() + " --jsonl " + badOut.string()), 2);
  EXPECT_FALSE(fs::exists(badOut));
}
