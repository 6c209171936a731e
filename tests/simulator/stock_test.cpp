// Stock builders, memory refusal, the .vxs round trip and the marching-cubes export.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include "core/errors.h"
#include "core/marching_cubes.h"
#include "core/memory.h"
#include "simulator/simulation.h"
#include "simulator/stock.h"
#include "simulator/stock_io.h"

namespace voxcam::simulator {
namespace {

Aabb box(Vec3d lo, Vec3d hi) {
  Aabb b;
  b.extend(lo);
  b.extend(hi);
  return b;
}

std::string tmpPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("voxcam_sim_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

TEST(Stock, BoxAndCylinderVolumes) {
  const Stock b = Stock::box(box({0, 0, -5}, {10, 8, 0}), 0.1);
  EXPECT_NEAR(b.insideVolume(), 400.0, 0.002 * 400);
  const Stock c = Stock::cylinderX(0, 20, 5, 0.1);
  const double vc = kPi * 25 * 20;
  EXPECT_NEAR(c.insideVolume(), vc, 0.003 * vc);
  EXPECT_NEAR(c.materialRadius(), 5.0, 1e-12);
  // Surface at the faces: raycast down onto the top.
  const auto t = b.raycast(Vec3d(5.03, 4.01, 1), Vec3d(0, 0, -1), 3, 1e-6);
  ASSERT_TRUE(t);
  EXPECT_NEAR(*t, 1.0, 0.003);
}

TEST(Stock, MemoryRefusalNamesTheSize) {
  setMemoryBudget(64ull << 20);
  try {
    Stock::box(box({0, 0, -50}, {100, 100, 0}), 0.01);
    setMemoryBudget(0);
    FAIL() << "expected a ResourceError";
  } catch (const ResourceError& e) {
    setMemoryBudget(0);
    const std::string msg = e.what();
    EXPECT_NE(msg.find("needs"), std::string::npos) << msg;
    EXPECT_NE(msg.find("GiB"), std::string::npos) << msg;
    EXPECT_NE(msg.find("finest voxel that fits is"), std::string::npos) << msg;
    // The size it offers does fit.
    const size_t p = msg.find("fits is ");
    const double v = std::stod(msg.substr(p + 8));
    EXPECT_GT(v, 0.01);
    setMemoryBudget(64ull << 20);
    EXPECT_NO_THROW(Stock::checkBudget(box({0, 0, -50}, {100, 100, 0}), v, -1,
                                       2 * (100 * 100 + 2 * 100 * 50), "stock"));
    setMemoryBudget(0);
  }
}

TEST(Stock, FileRoundTripKeepsBytesAndAttribution) {
  Stock s = Stock::box(box({0, 0, -3}, {10, 10, 0}), 0.1);
  gcode::Move m;
  m.kind = gcode::MoveKind::Feed;
  m.from = Vec4d(2, 5, -1, 0);
  m.to = Vec4d(8, 5, -1, 0);
  m.line = 7;
  m.tool = 1;
  {
    SimulationOptions o;
    o.backend = Backend::Cpu;
    Simulation sim(s, {{1, Cutter::ball(3)}}, o);
    sim.run({m});
    sim.finish();
  }
  for (bool rle : {true, false}) {
    const std::string path = tmpPath(rle ? "rle.vxs" : "raw.vxs");
    saveStock(s, path, rle);
    const Stock r = loadStock(path);
    std::filesystem::remove(path);
    ASSERT_EQ(r.spec().dims, s.spec().dims);
    EXPECT_EQ(r.allocatedBricks(), s.allocatedBricks());
    size_t cutVoxels = 0;
    for (int k = 0; k < s.spec().dims.z(); ++k)
      for (int j = 0; j < s.spec().dims.y(); ++j)
        for (int i = 0; i < s.spec().dims.x(); ++i) {
          ASSERT_EQ(r.get(i, j, k), s.get(i, j, k));
          ASSERT_EQ(r.moveAt(i, j, k), s.moveAt(i, j, k));
          cutVoxels += s.moveAt(i, j, k) != kNoMove;
        }
    EXPECT_GT(cutVoxels, 1000u);
    EXPECT_DOUBLE_EQ(r.insideVolume(), s.insideVolume());
  }
  // Garbage and truncation are input errors, not crashes.
  const std::string bad = tmpPath("bad.vxs");
  {
    std::ofstream f(bad, std::ios::binary);
    f << "VXCSTK01 not really";
  }
  EXPECT_THROW(loadStock(bad), InputError);
  saveStock(s, bad, true);
  std::filesystem::resize_file(bad, std::filesystem::file_size(bad) / 2);
  EXPECT_THROW(loadStock(bad), InputError);
  std::filesystem::remove(bad);
}

TEST(MarchingCubes, SphereIsClosedOrientedAndHasTheVolume) {
  const double R = 3.0;
  Aabb b = box({-R, -R, -R}, {R, R, R});
  const Stock s = Stock::fromSdf(b, 0.1, 4 * kPi * R * R, [R](const Vec3d& p) { return p.norm() - R; });
  const Mesh m = marchingCubes(s.view());
  ASSERT_GT(m.triangles.size(), 1000u);
  double vol = 0;
  std::map<std::pair<int, int>, int> edges;
  for (const auto& t : m.triangles) {
    const Vec3d a = m.vertices[size_t(t[0])], c = m.vertices[size_t(t[1])],
                d = m.vertices[size_t(t[2])];
    vol += a.dot(c.cross(d)) / 6;
    for (int q = 0; q < 3; ++q) ++edges[{t[q], t[(q + 1) % 3]}];
  }
  const double truth = 4.0 / 3 * kPi * R * R * R;
  EXPECT_NEAR(vol, truth, 0.003 * truth);  // > 0: outward
  // Closed and consistently oriented: every directed edge once, its reverse once.
  for (const auto& [e, n] : edges) {
    ASSERT_EQ(n, 1);
    ASSERT_EQ(edges.count({e.second, e.first}), 1u);
  }
  for (const Vec3d& v : m.vertices) EXPECT_NEAR(v.norm(), R, 0.01);
  // The STL export writes them all.
  const std::string stl = tmpPath("sphere.stl");
  EXPECT_EQ(exportStl(s, stl), m.triangles.size());
  EXPECT_EQ(std::filesystem::file_size(stl), 84 + 50 * m.triangles.size());
  std::filesystem::remove(stl);
}

}  // namespace
}  // namespace voxcam::simulator
