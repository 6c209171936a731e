// The whole relief job: image file → G-code (flat and 4-axis) read back by our interpreter, the
// target part watertight with the expected volume, roughing above the part, continuous A, G93,
// and bad options.
#include "planner/relief/relief_job.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "core/errors.h"
#include "core/mesh_check.h"
#include "gcode/interpreter.h"
#include "planner/relief/relief_pipeline.h"

using namespace voxcam;
using namespace voxcam::relief;

namespace {

std::string tmp(const std::string& name) { return ::testing::TempDir() + "relief_job_" + name; }

// 60 × 40 px: white with a dark round dimple (cone) and a black bar.
std::string writeImage() {
  cv::Mat m(40, 60, CV_8UC1, cv::Scalar(255));
  for (int r = 0; r < 40; ++r)
    for (int c = 0; c < 60; ++c) {
      const double d = std::hypot(c - 20, r - 20);
      if (d < 12) m.at<uint8_t>(r, c) = uint8_t(255 * d / 12);
      if (c >= 40 && c < 46 && r >= 8 && r < 32) m.at<uint8_t>(r, c) = 0;
    }
  const std::string p = tmp("img.png");
  cv::imwrite(p, m);
  return p;
}

ReliefJobOptions base() {
  ReliefJobOptions o;
  o.imagePath = writeImage();
  o.width = 30;  // 0.5 mm pixels, 20 mm high
  o.depth = 2;
  o.tool = "ball:2";
  o.stepover = 0.5;
  o.progress = false;
  return o;
}

}  // namespace

TEST(ReliefJob, FlatProgramAndPart) {
  ReliefJobOptions o = base();
  o.outPath = tmp("flat.ngc");
  o.partOut = tmp("flat.stl");
  o.roughTool = "flat:4";
  o.stepdown = 0.8;
  o.allowance = 0.3;
  const nlohmann::json j = runReliefJob(o);
  EXPECT_EQ(j["mode"], "flat");
  EXPECT_NEAR(j["size_mm"][1].get<double>(), 20, 1e-9);
  const gcode::MoveList moves = gcode::interpretFile(o.outPath);
  ASSERT_GT(moves.size(), 100u);
  double zmin = kInf, xmax = -kInf;
  for (const auto& m : moves) {
    zmin = std::min(zmin, m.to.z());
    xmax = std::max(xmax, m.to.x());
    EXPECT_EQ(m.to[3], 0.0);
  }
  EXPECT_GE(zmin, -2 - 1e-3);
  EXPECT_LT(zmin, -1.0);  // the ball reaches into the bar (6 px = 3 mm wide, 2 mm deep)
  EXPECT_NEAR(xmax, 30, 1e-3);
  EXPECT_LT(j["finish"]["points"].get<size_t>(), j["finish"]["dense_points"].get<size_t>());
  const Mesh part = loadMesh(o.partOut);
  const MeshReport rep = checkMesh(part);
  EXPECT_TRUE(rep.valid()) << rep.summary();
  // Volume: the block (to 2 mm below the deepest point) minus the cut-away relief.
  const Aabb b = part.bounds();
  EXPECT_NEAR(b.min.z(), -4, 0.05);
  EXPECT_GT(part.volume(), 0.9 * 30 * 20 * 4 - 30 * 20 * 2);
  EXPECT_LT(part.volume(), 30 * 20 * 4);
}

TEST(ReliefJob, CylinderExactProgramIsFourAxisWithContinuousA) {
  for (const char* dir : {"u", "v"}) {
    ReliefJobOptions o = base();
    o.cylinderRadius = 8;
    o.fullWrap = true;  // 20 mm of image over 2π·8 = 50.3 mm
    o.direction = dir;
    o.outPath = tmp(std::string("cyl_") + dir + ".ngc");
    o.partOut = tmp(std::string("cyl_") + dir + ".stl");
    o.inverseTime = true;
    const nlohmann::json j = runReliefJob(o);
    EXPECT_EQ(j["mode"], "cylinder");
    EXPECT_NEAR(j["size_mm"][1].get<double>(), 2 * kPi * 8, 1e-9);
    std::ifstream f(o.outPath);
    const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    if (std::string(dir) == "v") {
      EXPECT_NE(text.find("G93"), std::string::npos);  // feeds turning A
    }
    const gcode::MoveList moves = gcode::interpretFile(o.outPath);
    double amax = 0, rmin = kInf;
    for (const auto& m : moves) {
      EXPECT_NEAR(m.to.y(), 0, 1e-9);
      amax = std::max(amax, m.to[3]);
      if (m.kind == gcode::MoveKind::Feed) {
        rmin = std::min(rmin, m.to.z());
        // Within a pass A never jumps (no unwinding): each feed turns at most 5°.
        EXPECT_LE(std::abs(m.to[3] - m.from[3]), 5.0 + 1e-9) << "line " << m.line;
      }
    }
    EXPECT_GT(amax, 300);
    EXPECT_GE(rmin, 8 - 2 - 1e-3);
    EXPECT_LT(rmin, 7.0);
    const Mesh part = loadMesh(o.partOut);
    const MeshReport rep = checkMesh(part);
    EXPECT_TRUE(rep.valid()) << rep.summary();
    EXPECT_LT(part.volume(), kPi * 64 * 30);
    EXPECT_GT(part.volume(), kPi * 36 * 30);
    EXPECT_NEAR(part.bounds().max.z(), 8, 1e-3);
  }
}

TEST(ReliefJob, CylinderPartialWrapPartIsClosed) {
  ReliefJobOptions o = base();
  o.cylinderRadius = 10;
  o.wrap = "paper";
  o.outPath = tmp("cylp.ngc");
  o.partOut = tmp("cylp.stl");
  runReliefJob(o);
  const Mesh part = loadMesh(o.partOut);
  const MeshReport rep = checkMesh(part);
  EXPECT_TRUE(rep.valid()) << rep.summary();
}

TEST(ReliefJob, BadOptionsAreClearErrors) {
  ReliefJobOptions o = base();
  o.outPath = tmp("bad.ngc");
  o.cylinderRadius = 2;  // 20 mm of image > 2π·2
  EXPECT_THROW(runReliefJob(o), UsageError);
  o.cylinderRadius = 1.5;
  o.fullWrap = true;  // depth 2 > R
  EXPECT_THROW(runReliefJob(o), UsageError);
  o = base();
  o.outPath = tmp("bad.ngc");
  o.stepover = 0;
  EXPECT_THROW(runReliefJob(o), UsageError);
  o.stepover = 1;
  o.tool = "ball:-1";
  EXPECT_THROW(runReliefJob(o), InputError);
  o.tool = "ball:1";
  o.wrap = "tight";
  EXPECT_THROW(runReliefJob(o), UsageError);
  o.wrap = "exact";
  o.imagePath = tmp("nope.png");
  EXPECT_THROW(runReliefJob(o), InputError);
  std::FILE* f = std::fopen(tmp("bad.ngc").c_str(), "r");
  EXPECT_EQ(f, nullptr) << "no output on failure";
  if (f) std::fclose(f);
}
