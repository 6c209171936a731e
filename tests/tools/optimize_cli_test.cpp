// `voxcam optimize` through the CLI (issue 25): exit code, the three outputs, the report's chart.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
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

TEST(OptimizeCli, WritesProgramMetricsAndReport) {
  const fs::path dir = fs::temp_directory_path() / ("voxcam_optcli_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string prog = (dir / "side.ngc").string();
  const std::string text =
      "(side cut)\n"
      "G21 G90 G17\n"
      "G0 Z5\n"
      "S10000 M3\n"
      "G0 X-5 Y7.4\n"
      "G1 Z-2 F300\n"
      "G1 X18 F1000\n"
      "G0 Z5\n"
      "M2\n";
  std::ofstream(prog) << text;
  const std::string out = (dir / "out").string();
  std::string cmd = std::string("'") + VOXCAM_EXE + "' --quiet optimize --gcode '" + prog +
                    "' --blank box:0,-5,-4,22,5,0 --tool '{\"type\": \"flat\", \"D\": 6, "
                    "\"flutes\": 2}' --voxel 0.1 --chip-load 0.05 --out '" +
                    out + "' 2>&1";
  const int st = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 0);
  const std::string opt = slurp(out + "/optimized.ngc");
  EXPECT_EQ(opt.rfind("(side cut)\n(voxcam optimize: feeds hold chip load 0.05 mm/tooth)\n", 0), 0u)
      << opt;
  const auto m = nlohmann::json::parse(slurp(out + "/metrics.json"));
  ASSERT_TRUE(m.contains("feed_optimization"));
  EXPECT_EQ(m["verdict"], "pass");
  EXPECT_TRUE(m["feed_optimization"]["proof"]["stock_identical"].get<bool>());
  EXPECT_LT(m["feed_optimization"]["cycle_time_s"]["after"].get<double>(),
            m["feed_optimization"]["cycle_time_s"]["before"].get<double>());
  const std::string html = slurp(out + "/report.html");
  EXPECT_NE(html.find("<svg"), std::string::npos);
  EXPECT_NE(html.find("cycle time"), std::string::npos);
  EXPECT_EQ(slurp(prog), text);
  fs::remove_all(dir);
}

}  // namespace
