// The `voxcam simulate` job end to end through the library: program text -> metrics.json and files.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/errors.h"
#include "simulator/simulate_job.h"
#include "simulator/stock_io.h"

namespace voxcam::simulator {
namespace {

namespace fs = std::filesystem;

struct TempDir {
  fs::path path;
  TempDir() {
    path = fs::temp_directory_path() / ("voxcam_simjob_" + std::to_string(::getpid()));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
};

TEST(SimulateJob, WritesMetricsStockAndFindings) {
  TempDir tmp;
  const std::string prog = (tmp.path / "slot.ngc").string();
  {
    std::ofstream f(prog);
    f << "(slot with a ball, then a rapid through the stock)\n"  // 1
         "G21 G90 G17\n"                                          // 2
         "G0 Z5\n"                                                // 3 from the unknown start
         "G0 X2 Y5\n"                                             // 4
         "G1 Z-1 F300\n"                                          // 5
         "G1 X10\n"                                               // 6
         "G0 X11\n"                                               // 7 rapid in stock
         "G0 Z5\n"                                                // 8
         "M30\n";
  }
  SimulateJobOptions o;
  o.gcodePath = prog;
  o.blank = "box:0,0,-3,14,10,0";
  o.tools = {"ball:4"};
  o.voxel = 0.05;
  o.outDir = (tmp.path / "out").string();
  o.backend = Backend::Cpu;
  o.progress = false;
  const nlohmann::json m = runSimulateJob(o);
  // Slot: cap section (circle R = 2, height 1) over 9 mm, plus the plunge's spherical cap.
  const double R = 2, h = 1;
  const double seg = R * R * std::acos((R - h) / R) - (R - h) * std::sqrt(2 * R * h - h * h);
  const double vol = seg * 9 + kPi * h * h * (3 * R - h) / 3;
  EXPECT_NEAR(m["removed_volume_mm3"].get<double>(), vol, 0.01 * vol);
  EXPECT_EQ(m["moves"].get<int>(), 6);
  EXPECT_EQ(m["backend"].get<std::string>(), "cpu");
  EXPECT_DOUBLE_EQ(m["voxel_mm"].get<double>(), 0.05);
  // Feeds: 6 mm at F300 + 8 mm at F300 = 2.8 s; rapids at 5000 mm/min: 5 + √29 + 1 + 6 mm.
  const double rapid = (5 + std::sqrt(29.0) + 1 + 6) / 5000 * 60;
  EXPECT_NEAR(m["cycle_time"]["feed_s"].get<double>(), 2.8, 1e-9);
  EXPECT_NEAR(m["cycle_time"]["rapid_s"].get<double>(), rapid, 1e-9);
  EXPECT_NEAR(m["cycle_time_s"].get<double>(), m["cycle_time"]["total_s"].get<double>(), 1e-12);
  EXPECT_NEAR(m["cycle_time_s"].get<double>(), 2.8 + rapid, 1e-9);
  EXPECT_TRUE(m["timing_s"].contains("load"));
  EXPECT_TRUE(m["timing_s"].contains("simulate"));
  ASSERT_EQ(m["findings"].size(), 1u);
  EXPECT_EQ(m["findings"][0]["kind"], "rapid_in_stock");
  EXPECT_EQ(m["findings"][0]["line"].get<int>(), 7);
  const fs::path out = o.outDir;
  EXPECT_TRUE(fs::exists(out / "metrics.json"));
  EXPECT_TRUE(fs::exists(out / "stock.vxs"));
  EXPECT_GT(fs::file_size(out / "stock.stl"), 84u);
  for (const auto& e : fs::directory_iterator(out))
    EXPECT_NE(e.path().extension(), ".tmp") << e.path();
  // The saved stock carries the attribution: the slot floor names line 6.
  const Stock s = loadStock((out / "stock.vxs").string());
  const Vec3i ijk = ((Vec3d(6, 5, -1 - 0.025) - s.spec().origin) / 0.05).array().round().cast<int>();
  EXPECT_NE(s.moveAt(ijk.x(), ijk.y(), ijk.z()), kNoMove);
}

TEST(SimulateJob, BadInputsAreErrorsWithoutOutputs) {
  TempDir tmp;
  SimulateJobOptions o;
  o.gcodePath = (tmp.path / "missing.ngc").string();
  o.blank = "box:0,0,-3,12,10,0";
  o.tools = {"ball:4"};
  o.voxel = 0.1;
  o.outDir = (tmp.path / "out").string();
  o.progress = false;
  EXPECT_THROW(runSimulateJob(o), InputError);
  const std::string prog = (tmp.path / "p.ngc").string();
  std::ofstream(prog) << "G0 Z5\nG1 X1 F100\nM30\n";
  o.gcodePath = prog;
  o.blank = "box:0,0,0,0,0,0";
  EXPECT_THROW(runSimulateJob(o), InputError);
  o.blank = "box:0,0,-3,12,10,0";
  o.tools = {"ball:-4"};
  EXPECT_THROW(runSimulateJob(o), InputError);
  o.tools = {"T1=ball:4", "flat:3"};
  EXPECT_THROW(runSimulateJob(o), UsageError);
  EXPECT_FALSE(fs::exists(tmp.path / "out" / "metrics.json"));
}

}  // namespace
}  // namespace voxcam::simulator
