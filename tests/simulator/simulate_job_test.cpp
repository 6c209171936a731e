// The `voxcam simulate` job end to end through the library: program text -> metrics.json and files.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <future>
#include <thread>

#include "core/errors.h"
#include "tests/common/temp_dir.h"
#include "core/mesh.h"
#include "core/progress.h"
#include "simulator/simulate_job.h"
#include "simulator/stock.h"
#include "simulator/stock_io.h"

namespace voxcam::simulator {
namespace {

namespace fs = std::filesystem;

using tests::TempDir;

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

// Ctrl-C (the cancel flag SIGINT sets, core/progress.h) stops the cut within half a second,
// also without a progress display and for programs of fewer moves than the progress threshold,
// and nothing is written.
TEST(SimulateJob, CtrlCStopsTheCutWithoutOutputs) {
  TempDir tmp;
  const std::string prog = (tmp.path / "long.ngc").string();
  {
    std::ofstream f(prog);
    f << "G21 G90\nG0 Z5\nG0 X1 Y1\nG1 Z-1 F1000\n";
    for (int i = 0; i < 4000; ++i) f << "G1 X" << (i % 2 ? 1 : 29) << " Y" << 1 + 0.005 * i << "\n";
    f << "M30\n";
  }
  SimulateJobOptions o;
  o.gcodePath = prog;
  o.blank = "box:0,0,-3,30,25,0";
  o.tools = {"flat:3"};
  o.voxel = 0.05;
  o.outDir = (tmp.path / "out").string();
  o.backend = Backend::Cpu;
  o.progress = false;
  resetCancel();
  auto job = std::async(std::launch::async, [&] { runSimulateJob(o); });
  // Let it get into the cut (building the stock takes a moment), then "press Ctrl-C".
  ASSERT_EQ(job.wait_for(std::chrono::milliseconds(1500)), std::future_status::timeout)
      << "the program finished before the interrupt: make it longer";
  requestCancel();
  const auto t0 = std::chrono::steady_clock::now();
  const std::future_status st = job.wait_for(std::chrono::seconds(20));
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  resetCancel();
  ASSERT_EQ(st, std::future_status::ready);
  EXPECT_THROW(job.get(), CancelledError);
  // 0.5 s on an idle machine; the shared test machine gets some slack.
  EXPECT_LT(waited, 2.0);
  EXPECT_FALSE(fs::exists(tmp.path / "out" / "metrics.json"));
  EXPECT_FALSE(fs::exists(tmp.path / "out" / "stock.vxs"));
}

// A mesh blank with a hole has no inside: refused, naming what is wrong.
TEST(SimulateJob, OpenMeshBlankIsRefused) {
  TempDir tmp;
  // A unit cube missing its top face (two triangles).
  Mesh m;
  m.vertices = {{0, 0, 0}, {10, 0, 0}, {10, 10, 0}, {0, 10, 0},
                {0, 0, 10}, {10, 0, 10}, {10, 10, 10}, {0, 10, 10}};
  m.triangles = {{0, 2, 1}, {0, 3, 2}, {0, 1, 5}, {0, 5, 4}, {1, 2, 6}, {1, 6, 5},
                 {2, 3, 7}, {2, 7, 6}, {3, 0, 4}, {3, 4, 7}};
  const std::string stl = (tmp.path / "open.stl").string();
  saveStl(m, stl);
  try {
    Stock::fromBlank(stl, 0.5);
    FAIL() << "an open mesh blank was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("mesh blank is not closed"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace voxcam::simulator
