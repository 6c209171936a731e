// `voxcam plan` end to end: a generated part (STL) → G-code file; usage and input errors.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/mesh.h"
#include "planner/test_parts.h"
#include "tests/common/files.h"
#include "tests/common/cli.h"

namespace {

using ::voxcam::tests::slurp;

// Without --quiet, as the plan CLI tests always ran.
int runVoxcam(const std::string& args, std::string* err = nullptr) {
  return ::voxcam::tests::runVoxcam(args, err, false);
}

// A closed 16 × 12 block with a bump on top (height field + walls + bottom).
voxcam::Mesh bumpBlock() {
  auto f = [](double x, double y) { return 3 + 2 * std::exp(-((x - 8) * (x - 8) + (y - 6) * (y - 6)) / 8); };
  return voxcam::planner::heightFieldMesh(f, 0, 16, 0, 12, 32, 24, 0.0);
}

}  // namespace

TEST(PlanCli, WritesGcodeWithFeedsAndSpindle) {
  const auto dir = std::filesystem::path(::testing::TempDir()) / ("plan_cli_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const std::string stl = (dir / "part.stl").string(), ngc = (dir / "part.ngc").string();
  voxcam::saveStl(bumpBlock(), stl);
  std::string err;
  ASSERT_EQ(runVoxcam("plan --part " + stl + " --voxel 0.3 --finish ball:3 --scallop 0.02 --rough flat:4 "
                "--stepdown 1.5 --allowance 0.3 --blank box:0,0,0,16,12,6 --feed 1500 "
                "--plunge-feed 250 --spindle 15000 --post linuxcnc -o " + ngc, &err),
            0) << err;
  const std::string g = slurp(ngc);
  EXPECT_NE(g.find("G1"), std::string::npos);
  EXPECT_NE(g.find("F1500"), std::string::npos);
  EXPECT_NE(g.find("F250"), std::string::npos);
  EXPECT_NE(g.find("S15000"), std::string::npos);
  // Bad tool: exit 2, one error line, no output file.
  const std::string bad = (dir / "bad.ngc").string();
  EXPECT_EQ(runVoxcam("plan --part " + stl + " --voxel 0.3 --finish ball:-1 --stepover 1 -o " + bad, &err), 2);
  EXPECT_NE(err.find("voxcam: error:"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(bad));
  // Both interval options, or neither: usage errors.
  EXPECT_EQ(runVoxcam("plan --part " + stl + " --voxel 0.3 --finish ball:3 --stepover 1 --scallop 0.1 -o " + bad), 2);
  EXPECT_EQ(runVoxcam("plan --part " + stl + " --voxel 0.3 --finish ball:3 -o " + bad), 2);
  EXPECT_EQ(runVoxcam("plan --part " + stl + " --voxel 0.3 --finish ball:3 --stepover 1 --climb --conventional -o " + bad), 2);
  // Missing part file: input error.
  EXPECT_EQ(runVoxcam("plan --part " + (dir / "missing.stl").string() + " --voxel 0.3 --finish ball:3 --stepover 1 -o " + bad), 2);
  std::filesystem::remove_all(dir);
}
