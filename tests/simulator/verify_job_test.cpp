// The verify job through the library: files, metrics keys, deviation.bin layout, verdicts.
#include "simulator/verify_job.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "core/errors.h"
#include "core/mesh.h"
#include "tests/common/temp_dir.h"
#include "tests/simulator/measure_test_util.h"

namespace voxcam::simulator {
namespace {

namespace fs = std::filesystem;

using tests::TempDir;

// Ball 2 over a 6×6 plate at z = 0 with stepover 0.2 (scallop 0.0101 mm); `plunge` adds a 30 µm
// plunge at line 3 + 4·31 + 2.
std::string program(bool plunge) {
  std::string g = "G21 G90 G17\nG0 Z2\n";
  for (int k = -1; k <= 30; ++k) {
    const double y = 0.2 * k;
    g += "G0 X-2 Y" + std::to_string(y) + "\nG1 Z0 F800\nG1 X8\nG0 Z2\n";
  }
  if (plunge) g += "G0 X3 Y3\nG1 Z-0.03\nG0 Z2\n";
  g += "M30\n";
  return g;
}

VerifyJobOptions options(const TempDir& t, bool plunge) {
  const std::string prog = (t.path / (plunge ? "p.ngc" : "a.ngc")).string();
  std::ofstream(prog) << program(plunge);
  Aabb b;
  b.extend(Vec3d(0, 0, -1));
  b.extend(Vec3d(6, 6, 0));
  const std::string part = (t.path / "part.stl").string();
  saveStl(testutil::boxMesh(b), part);
  VerifyJobOptions o;
  o.gcodePath = prog;
  o.partPath = part;
  o.blank = "box:0,0,-1,6,6,0.3";
  o.tools = {"ball:2"};
  o.voxel = 0.1;
  o.outDir = (t.path / "out").string();
  o.backend = Backend::Cpu;
  o.progress = false;
  return o;
}

TEST(VerifyJob, PassWritesAllFiles) {
  TempDir t;
  const VerifyJobOptions o = options(t, false);
  const VerifyResult r = runVerifyJob(o);
  EXPECT_TRUE(r.pass) << r.metrics.dump(2);
  const nlohmann::json& m = r.metrics;
  for (const char* k : {"voxel_mm", "backend", "moves", "removed_volume_mm3", "cycle_time_s",
                        "gouge", "residual", "scallop", "uncut", "timing_s", "verdict", "checks",
                        "inputs", "uncertainty_mm", "deviation_histogram", "findings"})
    EXPECT_TRUE(m.contains(k)) << k;
  for (const char* k : {"load", "simulate", "measure", "render"})
    EXPECT_TRUE(m["timing_s"].contains(k)) << k;
  EXPECT_EQ(m["verdict"], "pass");
  EXPECT_NEAR(m["scallop"]["max_mm"].get<double>(), 1 - std::sqrt(1 - 0.01), 0.002);
  EXPECT_NEAR(m["uncertainty_mm"].get<double>(), 0.1 * (4.0 / 256 + 0.005 + 1e-4), 1e-12);
  EXPECT_EQ(m["gouge"]["count"].get<int>(), 0);
  EXPECT_EQ(m["inputs"]["blank"], o.blank);
  EXPECT_TRUE(fs::path(m["inputs"]["part"].get<std::string>()).is_absolute());
  const fs::path out = o.outDir;
  for (const char* f : {"metrics.json", "junit.xml", "stock.vxs", "deviation.bin"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  for (const auto& e : fs::directory_iterator(out)) EXPECT_NE(e.path().extension(), ".tmp");
  // deviation.bin: header, count, 32 bytes per sample.
  std::ifstream f(out / "deviation.bin", std::ios::binary);
  char magic[8];
  uint64_t n = 0;
  f.read(magic, 8);
  f.read(reinterpret_cast<char*>(&n), 8);
  EXPECT_EQ(std::memcmp(magic, "VXDEV1\0\0", 8), 0);
  EXPECT_EQ(n, m["measure"]["samples"].get<uint64_t>());
  EXPECT_EQ(fs::file_size(out / "deviation.bin"), 16 + 32 * n);
  // Histogram counts add up to the samples.
  uint64_t total = 0;
  for (const auto& c : m["deviation_histogram"]["counts"]) total += c.get<uint64_t>();
  EXPECT_EQ(total, n);
}

TEST(VerifyJob, PlantedGougeFailsWithItsLine) {
  TempDir t;
  const VerifyResult r = runVerifyJob(options(t, true));
  EXPECT_FALSE(r.pass);
  const nlohmann::json& g = r.metrics["gouge"];
  EXPECT_NEAR(g["max_depth_mm"].get<double>(), 0.03, 0.002);
  ASSERT_GE(g["worst"].size(), 1u);
  const int plungeLine = 2 + 4 * 32 + 2;  // "G1 Z-0.03"
  EXPECT_EQ(g["worst"][0]["lines"][0].get<int>(), plungeLine) << g.dump(2);
  EXPECT_TRUE(g["worst"][0]["confirmed"].get<bool>());
  EXPECT_EQ(r.metrics["checks"][0]["name"], "max_gouge");
  EXPECT_FALSE(r.metrics["checks"][0]["pass"].get<bool>());
}

// The B-axis facing of measure_test_util.h: the +X side faced at B90 leaves the part exactly; the
// plunge 40 µm deeper is a gouge on that face, at the workpiece point R_y(90°)·tip, with its line.
TEST(VerifyJob, BAxisFacingOfTheSideFaceIsMeasuredInTheWorkpieceFrame) {
  TempDir t;
  for (bool plunge : {false, true}) {
    const std::string prog = (t.path / (plunge ? "b_gouge.ngc" : "b.ngc")).string();
    std::ofstream(prog) << testutil::bAxisFacingProgram(plunge);
    const std::string part = (t.path / "bpart.stl").string();
    saveStl(testutil::bAxisPart(), part);
    VerifyJobOptions o;
    o.gcodePath = prog;
    o.partPath = part;
    o.blank = testutil::kBAxisBlank;
    o.tools = {"flat:4"};
    o.voxel = 0.1;
    o.outDir = (t.path / (plunge ? "out_bg" : "out_b")).string();
    o.backend = Backend::Cpu;
    o.progress = false;
    const VerifyResult r = runVerifyJob(o);
    const nlohmann::json& m = r.metrics;
    EXPECT_NEAR(m["removed_volume_mm3"].get<double>(), 8 * 8 * 1 + (plunge ? 0.04 * 4 * kPi : 0),
                0.01 * 64)
        << plunge;
    if (!plunge) {
      EXPECT_TRUE(r.pass) << m.dump(2);
      EXPECT_EQ(m["gouge"]["count"].get<int>(), 0);
      EXPECT_LE(m["residual"]["max_mm"].get<double>(), m["uncertainty_mm"].get<double>() + 1e-3);
      continue;
    }
    EXPECT_FALSE(r.pass);
    const nlohmann::json& gj = m["gouge"];
    EXPECT_NEAR(gj["max_depth_mm"].get<double>(), 0.04, 0.002) << gj.dump(2);
    ASSERT_GE(gj["worst"].size(), 1u);
    EXPECT_EQ(gj["worst"][0]["lines"][0].get<int>(), 19) << gj.dump(2);
    // Machine tip (1, 0.5, 2.96) at B90 is workpiece (2.96, 0.5, −1); the flat bottom's gouge
    // lies on the face X = 3 within the tool's radius of (0.5, −1) in (Y, Z).
    const nlohmann::json& at = gj["worst"][0]["at"];
    EXPECT_NEAR(at[0].get<double>(), 3.0, 0.05);
    EXPECT_LE(std::hypot(at[1].get<double>() - 0.5, at[2].get<double>() + 1), 2.0 + 0.1)
        << at.dump();
  }
}

TEST(VerifyJob, BadSpecIsAnInputErrorBeforeAnyOutput) {
  TempDir t;
  VerifyJobOptions o = options(t, false);
  o.spec = nlohmann::json::parse(R"({"max_gouge_mmm": 1})");
  EXPECT_THROW(runVerifyJob(o), InputError);
  EXPECT_FALSE(fs::exists(fs::path(o.outDir) / "metrics.json"));
}

}  // namespace
}  // namespace voxcam::simulator
