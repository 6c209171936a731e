// `voxcam simulate` on a program as a post writes it (issue 21): cutter compensation with the
// --tool's diameter, an operation in a subroutine file found through --subroutine-path, and a
// machine profile (--machine) whose travel limit one move passes and whose tool-change time and
// operation headings time the cycle.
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

TEST(PostedProgramCli, CompensationSubroutineFileAndMachineProfile) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("posted_cli_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "subs");
  // The outline of the square (10,10)-(30,30), G41 D1 (the controller offsets by the cutter).
  std::ofstream(dir / "subs" / "outline.ngc") << "o<outline> sub\n"
                                                  "G41 D1\n"
                                                  "G1 X10 Y10\n"
                                                  "G1 Y30\n"
                                                  "G1 X30\n"
                                                  "G1 Y10\n"
                                                  "G1 X10\n"
                                                  "G40\n"
                                                  "G0 X0 Y-5\n"
                                                  "o<outline> endsub\n";
  std::ofstream(dir / "prog.ngc") << "G21 G90 G17\n"
                                     "(Contour)\n"
                                     "T1 M6\n"
                                     "S10000 M3\n"
                                     "G0 X0 Y-5 Z5\n"
                                     "G1 Z-2 F600\n"
                                     "o<outline> call\n"
                                     "G0 Z5\n"
                                     "(Park)\n"
                                     "G0 X-120\n"
                                     "M30\n";
  std::ofstream(dir / "machine.json")
      << R"({"name": "test mill", "tool_change_s": 4, "travel": {"x": [-100, 100]}})";
  const std::string out = (dir / "out").string();
  std::string err;
  ASSERT_EQ(runVoxcam("simulate --gcode " + (dir / "prog.ngc").string() +
                    " --blank box:0,0,-4,40,40,0 --tool T1=flat:6 --voxel 0.2 --machine " +
                    (dir / "machine.json").string() + " --subroutine-path " +
                    (dir / "subs").string() + " --out " + out,
                &err),
            0)
      << err;
  const nlohmann::json m = nlohmann::json::parse(slurp(out + "/metrics.json"));
  EXPECT_EQ(m["machine"], "test mill");
  ASSERT_EQ(m["travel"]["count"], 1) << m["travel"].dump();
  EXPECT_EQ(m["travel"]["events"][0]["line"], 10);
  EXPECT_EQ(m["travel"]["events"][0]["axis"], "X");
  EXPECT_DOUBLE_EQ(m["travel"]["events"][0]["past_mm"].get<double>(), 20.0);
  // The over-travel is a collision of class travel (so it fails verify and run).
  EXPECT_EQ(m["collisions"]["by_class"]["travel"], 1) << m["collisions"].dump();
  const auto& ops = m["cycle_time"]["per_operation"];
  ASSERT_EQ(ops.size(), 2u) << ops.dump();
  EXPECT_EQ(ops[0]["name"], "Contour");
  EXPECT_EQ(ops[1]["name"], "Park");
  EXPECT_NEAR(m["cycle_time"]["tool_change_s"].get<double>(), 4.0, 1e-9);
  // (the compensated walls themselves: tests/simulator/cutter_comp_cut_test.cpp)
  EXPECT_GT(m["removed_volume_mm3"].get<double>(), 0.0);
  fs::remove_all(dir);
}
