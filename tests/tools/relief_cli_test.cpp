// `voxcam relief` end to end through the binary: a flat and a 4-axis program from a BMP, the part
// STL, the summary, and bad inputs as one error line with exit code 2 and no output file.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tests/common/files.h"

namespace {

struct Result {
  int code = -1;
  std::string out, err;
};

using ::voxcam::tests::slurp;

std::string tmp(const std::string& n) {
  return ::testing::TempDir() + "relief_cli_" + std::to_string(getpid()) + "_" + n;
}

Result runRelief(const std::vector<std::string>& args) {
  std::string cmd = "'" VOXCAM_EXE "'";
  for (const auto& a : args) cmd += " '" + a + "'";
  const std::string o = tmp("out.txt"), e = tmp("err.txt");
  cmd += " >'" + o + "' 2>'" + e + "' </dev/null";
  const int st = std::system(cmd.c_str());
  Result r;
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  r.out = slurp(o);
  r.err = slurp(e);
  return r;
}

// 24-bit BMP, w × h, white with a dark disc.
void writeBmp(const std::string& path, int w, int h) {
  const int row = (3 * w + 3) / 4 * 4;
  std::vector<uint8_t> b(size_t(54 + row * h), 0);
  auto p32 = [&](size_t o, uint32_t v) {
    for (int k = 0; k < 4; ++k) b[o + size_t(k)] = uint8_t(v >> (8 * k));
  };
  b[0] = 'B';
  b[1] = 'M';
  p32(2, uint32_t(b.size()));
  p32(10, 54);
  p32(14, 40);
  p32(18, uint32_t(w));
  p32(22, uint32_t(h));
  b[26] = 1;
  b[28] = 24;
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) {
      const double d = std::hypot(c - w / 2.0, r - h / 2.0);
      const uint8_t v = d < w / 4.0 ? uint8_t(255 * d / (w / 4.0)) : 255;
      for (int k = 0; k < 3; ++k) b[size_t(54 + r * row + 3 * c + k)] = v;
    }
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char*>(b.data()), std::streamsize(b.size()));
}

// Bounds (x0, x1, y0, y1) of a binary STL's vertices.
std::array<double, 4> stlBoundsXY(const std::string& path) {
  const std::string b = slurp(path);
  std::array<double, 4> out{1e300, -1e300, 1e300, -1e300};
  if (b.size() < 84) return out;
  uint32_t n = 0;
  std::memcpy(&n, b.data() + 80, 4);
  for (size_t t = 0; t < n && 84 + 50 * (t + 1) <= b.size(); ++t)
    for (int v = 0; v < 3; ++v) {
      float p[3];
      std::memcpy(p, b.data() + 84 + 50 * t + 12 + 12 * v, 12);
      out[0] = std::min(out[0], double(p[0]));
      out[1] = std::max(out[1], double(p[0]));
      out[2] = std::min(out[2], double(p[1]));
      out[3] = std::max(out[3], double(p[1]));
    }
  return out;
}

void expectOneErrorLine(const Result& r) {
  EXPECT_EQ(r.err.rfind("voxcam: error: ", 0), 0u) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

}  // namespace

TEST(ReliefCli, FlatAndCylinderPrograms) {
  const std::string img = tmp("disc.bmp");
  writeBmp(img, 41, 31);
  Result r = runRelief({"relief", "--image", img, "--width", "20", "--depth", "2", "--tool", "ball:2",
                     "--stepover", "0.5", "--part-out", tmp("flat.stl"), "-o", tmp("flat.ngc"),
                     "--summary"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("\"mode\": \"flat\""), std::string::npos) << r.out;
  EXPECT_NE(slurp(tmp("flat.ngc")).find("G1"), std::string::npos);
  EXPECT_GT(slurp(tmp("flat.stl")).size(), 1000u);
  // The part spans the image's footprint exactly (pixel_footprint.h): 20 × 20·31/41 mm.
  const std::array<double, 4> b = stlBoundsXY(tmp("flat.stl"));
  EXPECT_NEAR(b[0], 0, 1e-3);
  EXPECT_NEAR(b[1], 20, 1e-3);
  EXPECT_NEAR(b[2], 0, 1e-3);
  EXPECT_NEAR(b[3], 20.0 * 31 / 41, 1e-3);
  r = runRelief({"relief", "--image",     img,      "--width",     "20",   "--depth",
              "2",      "--tool",      "ball:2", "--scallop",   "0.01", "--cylinder-radius",
              "6",      "--wrap",      "exact",  "--direction", "v",    "--inverse-time",
              "-o",     tmp("cyl.ngc")});
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string g = slurp(tmp("cyl.ngc"));
  EXPECT_NE(g.find(" A"), std::string::npos);
  EXPECT_NE(g.find("G93"), std::string::npos);
}

TEST(ReliefCli, BadInputsAreOneErrorLine) {
  const std::string bad = tmp("garbage.png");
  std::ofstream(bad) << "not an image at all";
  Result r = runRelief({"relief", "--image", bad, "--width", "20", "--depth", "2", "--tool", "ball:2",
                     "--stepover", "0.5", "-o", tmp("bad.ngc")});
  EXPECT_EQ(r.code, 2);
  expectOneErrorLine(r);
  EXPECT_NE(r.err.find("unsupported image format"), std::string::npos) << r.err;
  std::FILE* f = std::fopen(tmp("bad.ngc").c_str(), "r");
  EXPECT_EQ(f, nullptr);
  if (f) std::fclose(f);
  const std::string img = tmp("disc2.bmp");
  writeBmp(img, 41, 31);
  r = runRelief({"relief", "--image", img, "--width", "20", "--depth", "2", "--tool", "ball:2",
              "--stepover", "0.5", "--cylinder-radius", "1", "-o",
              tmp("bad.ngc")});  // 15 mm over 2π mm
  EXPECT_EQ(r.code, 2);
  expectOneErrorLine(r);
  r = runRelief({"relief", "--image", img, "--width", "20", "--depth", "2", "--tool", "ball:2", "-o",
              tmp("bad.ngc")});
  EXPECT_EQ(r.code, 2);
  expectOneErrorLine(r);
}

// The CLI loads imgcodecs from voxcam-imgcodecs.so beside it (planner/relief/image_load.h) only for
// images other than PNG: a copy of the binary alone (no module beside it) says in one line what is
// missing for a BMP, writes nothing, and needs no module for --version. (PNG without the module:
// tests/relief/image_png_test.cpp shows the direct decoder equals OpenCV's.)
TEST(ReliefCli, ModulesAreLoadedOnlyWhenNeeded) {
  namespace fs = std::filesystem;
  const fs::path exe(VOXCAM_EXE);
  if (!VOXCAM_CLI_MODULES || !fs::exists(exe.parent_path() / "voxcam-imgcodecs.so"))
    GTEST_SKIP() << "voxcam is built with render/imgcodecs linked in (VOXCAM_CLI_MODULES=OFF)";
  const std::string bmp = tmp("mod.bmp");
  writeBmp(bmp, 41, 31);
  Result r = runRelief({"relief", "--image", bmp, "--width", "20", "--depth", "2", "--tool",
                     "ball:2", "--stepover", "0.5", "-o", tmp("mod_ref.ngc")});
  ASSERT_EQ(r.code, 0) << r.err;
  const fs::path alone = fs::path(tmp("alone"));
  fs::create_directories(alone);
  fs::copy_file(exe, alone / "voxcam", fs::copy_options::overwrite_existing);
  std::string exeQuoted = "'";  // piecewise: GCC 12 -Wrestrict on "'" + string (PR 105329)
  exeQuoted += (alone / "voxcam").string();
  exeQuoted += '\'';
  const std::string cmd = exeQuoted + " relief --image '" + bmp +
                          "' --width 20 --depth 2 --tool ball:2 --stepover 0.5 -o '" +
                          tmp("mod_bmp.ngc") + "' 2>'" + tmp("mod_err.txt") + "'";
  const int st = std::system(cmd.c_str());
  EXPECT_EQ(WIFEXITED(st) ? WEXITSTATUS(st) : -1, 2);
  const std::string err = slurp(tmp("mod_err.txt"));
  EXPECT_EQ(err.rfind("voxcam: error: cannot load the image codec", 0), 0u) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_FALSE(fs::exists(tmp("mod_bmp.ngc")));
  // --version needs no module at all.
  EXPECT_EQ(std::system((exeQuoted + " --version >/dev/null").c_str()), 0);
  fs::remove_all(alone);
}
