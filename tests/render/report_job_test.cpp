// The report job on verify-style result directories: files written, report.html well formed
// (tag balance here, python3's html.parser when present), every embedded image decodes, every
// metric key of metrics.json appears; the developed map for a cylinder blank.
#include "render/report_job.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <sstream>

#include "core/errors.h"
#include "render/color_map.h"
#include "render/render_fixture.h"
#include "tests/common/files.h"

namespace voxcam::render {
namespace {

using testing::TempDir;
namespace fs = std::filesystem;

using ::voxcam::tests::slurp;

std::vector<uint8_t> unbase64(const std::string& s) {
  auto val = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
  };
  std::vector<uint8_t> out;
  uint32_t acc = 0;
  int bits = 0;
  for (char c : s) {
    const int v = val(c);
    if (v < 0) continue;
    acc = (acc << 6) | uint32_t(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(uint8_t((acc >> bits) & 0xFF));
    }
  }
  return out;
}

// Every element opened is closed in order (void elements and "/>" excepted).
std::string tagBalanceError(const std::string& html) {
  static const std::set<std::string> kVoid = {"meta", "img", "br", "hr", "input", "link"};
  std::vector<std::string> stack;
  size_t i = 0;
  while ((i = html.find('<', i)) != std::string::npos) {
    const size_t j = html.find('>', i);
    if (j == std::string::npos) return "unterminated tag at " + std::to_string(i);
    const std::string tag = html.substr(i + 1, j - i - 1);
    i = j + 1;
    if (tag.empty() || tag[0] == '!') continue;
    const bool closing = tag[0] == '/';
    std::string name = tag.substr(closing ? 1 : 0);
    name = name.substr(0, name.find_first_of(" \t\n/"));
    if (closing) {
      if (stack.empty() || stack.back() != name)
        return "</" + name + "> closes <" + (stack.empty() ? "" : stack.back()) + ">";
      stack.pop_back();
    } else if (!kVoid.count(name) && tag.back() != '/') {
      stack.push_back(name);
    }
  }
  return stack.empty() ? "" : "<" + stack.back() + "> never closed";
}

void collectKeys(const nlohmann::json& j, std::set<std::string>& keys) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      keys.insert(it.key());
      collectKeys(it.value(), keys);
    }
  } else if (j.is_array()) {
    for (const auto& e : j) collectKeys(e, keys);
  }
}

std::vector<cv::Mat> embeddedImages(const std::string& html) {
  std::vector<cv::Mat> out;
  const std::string tag = "data:image/png;base64,";
  size_t i = 0;
  while ((i = html.find(tag, i)) != std::string::npos) {
    i += tag.size();
    const size_t j = html.find('"', i);
    const std::vector<uint8_t> png = unbase64(html.substr(i, j - i));
    out.push_back(cv::imdecode(png, cv::IMREAD_COLOR));
    i = j;
  }
  return out;
}

TEST(ReportJob, FloorSceneReportIsCompleteAndWellFormed) {
  TempDir tmp("report");
  const nlohmann::json metrics = testing::makeResultDir(tmp.path, testing::floorScene());
  ReportJobOptions o;
  o.dir = tmp.path.string();
  o.views = {"iso", "top"};
  o.width = 320, o.height = 240;
  o.closeups = 2;
  o.progress = false;
  const auto files = runReportJob(o);
  ASSERT_FALSE(files.empty());
  EXPECT_EQ(fs::path(files.back()).filename(), "report.html");
  for (const char* f : {"iso.png", "top.png", "toolpath.png", "closeup_1.png", "report.html"})
    EXPECT_TRUE(fs::exists(tmp.path / f)) << f;
  for (const auto& e : fs::directory_iterator(tmp.path))
    EXPECT_NE(e.path().extension(), ".tmp") << e.path();
  const cv::Mat iso = cv::imread((tmp.path / "iso.png").string());
  EXPECT_EQ(iso.cols, 320);
  EXPECT_EQ(iso.rows, 240);

  const std::string html = slurp(tmp.path / "report.html");
  EXPECT_EQ(tagBalanceError(html), "");
  const auto images = embeddedImages(html);
  EXPECT_EQ(images.size(), files.size() - 1);  // every PNG written is embedded
  for (const auto& im : images) {
    ASSERT_FALSE(im.empty());
    EXPECT_GE(im.cols, 160);
  }
  // Every key of metrics.json (as the report job left it: timing_s.render added) appears.
  const nlohmann::json after = nlohmann::json::parse(slurp(tmp.path / "metrics.json"));
  EXPECT_TRUE(after["timing_s"].contains("render"));
  std::set<std::string> keys;
  collectKeys(after, keys);
  for (const auto& k : keys) EXPECT_NE(html.find(k), std::string::npos) << k;
  // The checks with pass/fail, the verdict, the gouge line, the limits as the colour bar has them.
  EXPECT_NE(html.find(">FAIL<"), std::string::npos);
  EXPECT_NE(html.find("max_gouge"), std::string::npos);
  EXPECT_NE(html.find("<svg"), std::string::npos);
  const DeviationScale s = deviationScaleFromMetrics(metrics);
  EXPECT_NE(html.find(formatMm(s.gougeLimit) + " mm"), std::string::npos);
  ASSERT_FALSE(metrics["gouge"]["worst"].empty());
  EXPECT_EQ(metrics["gouge"]["worst"][0]["lines"][0].get<int>(), 15);
  EXPECT_NE(html.find("lines 15"), std::string::npos);

  // python3's own HTML parser, when there is one, agrees the document is balanced.
  if (std::system("python3 -c 'import html.parser' > /dev/null 2>&1") == 0) {
    const fs::path script = tmp.path / "check.py";
    std::ofstream(script) << R"(import sys, html.parser
VOID = {'meta','img','br','hr','input','link'}
class P(html.parser.HTMLParser):
    def __init__(self):
        super().__init__(); self.stack = []; self.imgs = 0; self.bad = None
    def handle_starttag(self, t, a):
        if t == 'img': self.imgs += 1
        if t not in VOID: self.stack.append(t)
    def handle_startendtag(self, t, a): pass
    def handle_endtag(self, t):
        if not self.stack or self.stack[-1] != t: self.bad = self.bad or t
        else: self.stack.pop()
p = P(); p.feed(open(sys.argv[1], encoding='utf-8').read()); p.close()
sys.exit(0 if p.bad is None and not p.stack and p.imgs > 0 else 1)
)";
    const std::string cmd =
        "python3 " + script.string() + " " + (tmp.path / "report.html").string();
    EXPECT_EQ(std::system(cmd.c_str()), 0);
  }

  if (const char* keep = std::getenv("VOXCAM_RENDER_KEEP"))
    for (const auto& f : files)
      fs::copy_file(f, fs::path(keep) / ("floor_" + fs::path(f).filename().string()),
                    fs::copy_options::overwrite_existing);
  // Images are deterministic: a second run writes the same view bytes.
  const std::string isoBytes = slurp(tmp.path / "iso.png");
  runReportJob(o);
  EXPECT_EQ(slurp(tmp.path / "iso.png"), isoBytes);
}

TEST(ReportJob, CylinderBlankGetsTheDevelopedMap) {
  TempDir tmp("cyl");
  testing::SceneSpec s;
  s.blank = "cyl:0,16,5";
  s.part = testing::cylinderMeshX(0, 16, 4.8, 96);
  s.tool = "flat:2";
  s.voxel = 0.2;
  s.program = "G21 G90\nG0 Z10\nG0 X8 Y0\nG1 Z4.5 F300\nG1 A360 F3600\nG0 Z10\nM30\n";
  const nlohmann::json m = testing::makeResultDir(tmp.path, s);
  EXPECT_GT(m["gouge"]["max_depth_mm"].get<double>(), 0.15);
  ReportJobOptions o;
  o.dir = tmp.path.string();
  o.views = {"iso"};
  o.width = 320, o.height = 240;
  o.closeups = 1;
  o.progress = false;
  runReportJob(o);
  ASSERT_TRUE(fs::exists(tmp.path / "developed.png"));
  const cv::Mat d = cv::imread((tmp.path / "developed.png").string());
  ASSERT_FALSE(d.empty());
  // A red band across all angles near X 8 (half the plot width): count red pixels per row.
  int rowsWithRed = 0;
  for (int y = 0; y < d.rows; ++y) {
    for (int x = 0; x < d.cols * 3 / 4; ++x) {
      const auto p = d.at<cv::Vec3b>(y, x);
      if (p[2] > p[1] + 60 && p[2] > p[0] + 60) {
        ++rowsWithRed;
        break;
      }
    }
  }
  EXPECT_GT(rowsWithRed, d.rows / 2);
  if (const char* keep = std::getenv("VOXCAM_RENDER_KEEP")) {
    for (const char* f : {"developed.png", "iso.png", "closeup_1.png", "report.html"})
      fs::copy_file(tmp.path / f, fs::path(keep) / (std::string("cyl_") + f),
                    fs::copy_options::overwrite_existing);
  }
}

TEST(ReportJob, BadDirectoriesAreInputErrors) {
  ReportJobOptions o;
  o.dir = "/nonexistent/voxcam/dir";
  o.progress = false;
  EXPECT_THROW(runReportJob(o), InputError);
  TempDir tmp("empty");
  o.dir = tmp.path.string();
  EXPECT_THROW(runReportJob(o), InputError);  // no metrics.json
  std::ofstream(tmp.path / "metrics.json") << "{\"voxel_mm\": 0.1}";
  EXPECT_THROW(runReportJob(o), InputError);  // no stock.vxs
  std::ofstream(tmp.path / "metrics.json") << "{not json";
  EXPECT_THROW(runReportJob(o), InputError);
  o.views = {"sideways"};
  EXPECT_THROW(runReportJob(o), UsageError);
}

}  // namespace
}  // namespace voxcam::render
