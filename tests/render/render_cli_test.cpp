// `voxcam report` and `voxcam render` through the binary (skipped when it is not built).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <opencv2/imgcodecs.hpp>

#include "render/render_fixture.h"

namespace voxcam::render {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

const fs::path kVoxcam = fs::path(VOXCAM_BINARY_DIR) / "tools" / "voxcam";

struct CliResult {
  int code;
  std::string err;
};

CliResult voxcam(const std::string& args, const fs::path& tmp) {
  const std::string errFile = (tmp / "stderr.txt").string();
  const std::string cmd = kVoxcam.string() + " --quiet " + args + " > /dev/null 2> " + errFile;
  const int st = std::system(cmd.c_str());
  std::ifstream f(errFile);
  std::stringstream s;
  s << f.rdbuf();
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, s.str()};
}

TEST(RenderCli, ReportAndRenderWriteImages) {
  if (!fs::exists(kVoxcam)) GTEST_SKIP() << "voxcam binary not built: " << kVoxcam;
  TempDir tmp("cli");
  const fs::path dir = tmp.path / "result";
  testing::makeResultDir(dir, testing::floorScene());
  CliResult r = voxcam(
      "report --dir " + dir.string() + " --views iso,top --size 320x240 --closeups 1", tmp.path);
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* f : {"iso.png", "top.png", "toolpath.png", "closeup_1.png", "report.html"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  EXPECT_FALSE(fs::exists(dir / "front.png"));

  const fs::path out = tmp.path / "one.png";
  r = voxcam("render " + dir.string() + " --view 30,40 --size 200x150 --ghost --toolpath -o " +
                 out.string(),
             tmp.path);
  ASSERT_EQ(r.code, 0) << r.err;
  const cv::Mat img = cv::imread(out.string());
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 200);
  EXPECT_EQ(img.rows, 150);

  r = voxcam("render --stock " + (dir / "stock.vxs").string() + " --color material --view top " +
                 "--view front --size 160x120 -o " + (tmp.path / "views").string(),
             tmp.path);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(tmp.path / "views" / "top.png"));
  EXPECT_TRUE(fs::exists(tmp.path / "views" / "front.png"));

  // Bad input: one error line, exit 2, no file.
  for (const std::string& bad :
       {std::string("render " + dir.string() + " --view sideways -o ") +
            (tmp.path / "x.png").string(),
        std::string("render --stock /nonexistent.vxs -o ") + (tmp.path / "x.png").string(),
        std::string("render " + dir.string() + " --size 12 -o ") + (tmp.path / "x.png").string(),
        std::string("report --dir /nonexistent/dir"),
        std::string("report ") + dir.string() + " --views iso,nowhere"}) {
    r = voxcam(bad, tmp.path);
    EXPECT_EQ(r.code, 2) << bad << "\n" << r.err;
    EXPECT_EQ(r.err.rfind("voxcam: error: ", 0), 0u) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
  EXPECT_FALSE(fs::exists(tmp.path / "x.png"));
}

}  // namespace
}  // namespace voxcam::render
