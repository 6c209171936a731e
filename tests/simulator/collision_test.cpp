// Collision checking (issue 20) against analytic truths: a holder plunging into the stock (line,
// depth, needed stick-out), a wall beside the holder (clearance), a neck-relieved tool against a
// plain shank, a clamp (fixture), the dogleg rapid. On the CPU here; collision_gpu_test.cpp runs
// the same cases on CUDA (VOXCAM_COLLISION_TEST_CUDA) and compares both backends on random moves.
#include "simulator/collision.h"

#include <gtest/gtest.h>

#include "tests/common/device.h"

#include <cmath>
#include <memory>
#include <random>

#include "core/cutter.h"
#include "core/errors.h"
#include "core/parallel.h"
#include "gcode/move.h"
#include "simulator/simulation.h"
#include "simulator/stock.h"

namespace voxcam::simulator {
namespace {

using gcode::Move;
using gcode::MoveKind;
using gcode::MoveList;

#if defined(VOXCAM_COLLISION_TEST_CUDA)
constexpr Backend kBackend = Backend::Cuda;
#define VOXCAM_COLLISION_SUITE CollisionCuda
#else
constexpr Backend kBackend = Backend::Cpu;
#define VOXCAM_COLLISION_SUITE Collision
#endif

class VOXCAM_COLLISION_SUITE : public ::testing::Test {
 protected:
  void SetUp() override {
    if (kBackend == Backend::Cuda) VOXCAM_SKIP_WITHOUT_CUDA();
  }
};

Move mv(MoveKind kind, Vec3d a, Vec3d b, int lineNo) {
  Move m;
  m.kind = kind;
  m.from = Vec4d(a.x(), a.y(), a.z(), 0);
  m.to = Vec4d(b.x(), b.y(), b.z(), 0);
  m.line = lineNo;
  m.feed = kind == MoveKind::Rapid ? 0 : 600;
  m.tool = 1;
  return m;
}

Aabb box(Vec3d lo, Vec3d hi) {
  Aabb b;
  b.extend(lo);
  b.extend(hi);
  return b;
}

struct SimRun {
  std::unique_ptr<Stock> stock;
  Collisions col;
};

SimRun simulate(const Aabb& blank, const std::string& tool, const MoveList& moves, double voxel,
                SimulationOptions so = {}) {
  SimRun r;
  r.stock = std::make_unique<Stock>(Stock::box(blank, voxel));
  so.backend = kBackend;
  so.progress = false;
  Simulation sim(*r.stock, {{1, Cutter::parse(tool)}}, so);
  sim.run(moves);
  sim.finish();
  r.col = sim.collisions();
  return r;
}

const CollisionEvent* first(const Collisions& c, const std::string& cls) {
  for (const CollisionEvent& e : c.events)
    if (e.cls == cls) return &e;
  return nullptr;
}

size_t countOf(const Collisions& c, const std::string& cls) {
  const auto it = c.counts.find(cls);
  return it == c.counts.end() ? 0 : it->second;
}

constexpr double kVoxel = 0.25;
// Byte quantisation of the stock's distance (w/128 with w = 2 voxels) plus float storage.
constexpr double kTol = 0.01;

const char* kHolderTool =
    R"({"type": "flat", "D": 6, "flute": 15, "stickout": 20, "holder": [{"h": 40, "d": 32}]})";

// 6 mm end mill, 20 mm stick-out, 32 mm holder, plunging 25 mm deep into the stock at line 11:
// the holder's nose goes 5 mm below the top; the needed stick-out is the plunge depth, 25 mm.
TEST_F(VOXCAM_COLLISION_SUITE, HolderPlungeHitsAtKnownLineAndDepth) {
  const MoveList moves = {mv(MoveKind::Rapid, {20, 20, 30}, {20, 20, 5}, 10),
                          mv(MoveKind::Feed, {20, 20, 5}, {20, 20, -25}, 11),
                          mv(MoveKind::Rapid, {20, 20, -25}, {20, 20, 30}, 12)};
  const SimRun r = simulate(box({0, 0, -30}, {40, 40, 0}), kHolderTool, moves, kVoxel);
  const CollisionEvent* e = first(r.col, "holder");
  ASSERT_NE(e, nullptr);
  EXPECT_EQ(e->line, 11);
  EXPECT_NEAR(e->depthMm, 5.0, kTol);
  EXPECT_GT(e->volumeMm3, 0.0);
  EXPECT_EQ(e->tool, "T1");
  EXPECT_EQ(countOf(r.col, "shank"), 0u);
  ASSERT_TRUE(r.col.perTool.count("T1"));
  const ToolClearance& tc = r.col.perTool.at("T1");
  ASSERT_TRUE(tc.neededStickout.has_value());
  EXPECT_NEAR(*tc.neededStickout, 25.0, kTol);
  ASSERT_TRUE(tc.holder.has_value());
  EXPECT_EQ(*tc.holder, 0.0);
}

// A 10 mm wide wall whose face is 1.0 mm from the holder as the tool passes beside it below the
// wall's top: clearance 1.0 within the uncertainty, no collision, nothing needed.
TEST_F(VOXCAM_COLLISION_SUITE, WallBesideHolderGivesClearance) {
  const MoveList moves = {mv(MoveKind::Rapid, {27, -30, 30}, {27, -30, -25}, 5),
                          mv(MoveKind::Feed, {27, -30, -25}, {27, 35, -25}, 6),
                          mv(MoveKind::Rapid, {27, 35, -25}, {27, 35, 30}, 7)};
  const SimRun r = simulate(box({0, 0, -30}, {10, 40, 0}), kHolderTool, moves, kVoxel);
  EXPECT_EQ(r.col.count(), 0u);
  const ToolClearance& tc = r.col.perTool.at("T1");
  ASSERT_TRUE(tc.holder.has_value());
  EXPECT_NEAR(*tc.holder, 1.0, kTol);
  EXPECT_EQ(tc.line, 6);
  EXPECT_FALSE(tc.neededStickout.has_value());
}

// The same wall 0.5 mm into the holder's path: a holder collision 0.5 deep at line 6.
TEST_F(VOXCAM_COLLISION_SUITE, WallIntoHolderIsACollision) {
  const MoveList moves = {mv(MoveKind::Rapid, {25.5, -30, 30}, {25.5, -30, -25}, 5),
                          mv(MoveKind::Feed, {25.5, -30, -25}, {25.5, 35, -25}, 6)};
  const SimRun r = simulate(box({0, 0, -30}, {10, 40, 0}), kHolderTool, moves, kVoxel);
  const CollisionEvent* e = first(r.col, "holder");
  ASSERT_NE(e, nullptr);
  EXPECT_EQ(e->line, 6);
  EXPECT_NEAR(e->depthMm, 0.5, kTol);
}

// A 4 mm cutter on a 6 mm shank rubs the walls of its own slot once the slot is deeper than the
// flutes; with a 3.8 mm neck to 30 mm the same program passes (neck 0.1 mm from the walls).
TEST_F(VOXCAM_COLLISION_SUITE, NeckReliefPassesWherePlainShankRubs) {
  MoveList moves;
  int line = 1;
  moves.push_back(mv(MoveKind::Rapid, {20, -5, 30}, {20, -5, 5}, line++));
  for (double z : {-4.0, -8.0, -12.0, -16.0}) {
    moves.push_back(mv(MoveKind::Feed, {20, -5, 5}, {20, -5, z}, line++));
    moves.push_back(mv(MoveKind::Feed, {20, -5, z}, {20, 45, z}, line++));
    moves.push_back(mv(MoveKind::Rapid, {20, 45, z}, {20, 45, 5}, line++));
    moves.push_back(mv(MoveKind::Rapid, {20, 45, 5}, {20, -5, 5}, line++));
  }
  const Aabb blank = box({0, 0, -20}, {40, 40, 0});
  const SimRun plain =
      simulate(blank, R"({"type": "flat", "D": 4, "flute": 8, "stickout": 40, "shank_d": 6})",
               moves, kVoxel);
  const CollisionEvent* e = first(plain.col, "shank");
  ASSERT_NE(e, nullptr);
  EXPECT_EQ(e->line, 11);  // the slot pass at z = -12: the shank starts at z = -4
  EXPECT_NEAR(e->depthMm, 1.0, kTol);
  EXPECT_GT(e->volumeMm3, 0.0);
  const SimRun neck = simulate(blank,
                               R"({"type": "flat", "D": 4, "flute": 8, "stickout": 40,
                                "shank_d": 6, "neck": {"d": 3.8, "length": 30}})",
                               moves, kVoxel);
  EXPECT_EQ(countOf(neck.col, "shank"), 0u);
  EXPECT_EQ(countOf(neck.col, "neck"), 0u);
  ASSERT_TRUE(neck.col.perTool.at("T1").shank.has_value());
  EXPECT_NEAR(*neck.col.perTool.at("T1").shank, 0.1, kTol);
}

// A clamp beside the blank, its top 5 mm above the blank's: a rapid at z = 2 across it hits it
// (line 22, with the flutes), the moves above and beside it do not.
TEST_F(VOXCAM_COLLISION_SUITE, ClampBoxHitAtKnownLine) {
  const MoveList moves = {mv(MoveKind::Rapid, {10, 20, 30}, {10, 20, 10}, 19),
                          mv(MoveKind::Rapid, {10, 20, 10}, {60, 20, 10}, 20),
                          mv(MoveKind::Rapid, {60, 20, 10}, {60, 20, 2}, 21),
                          mv(MoveKind::Rapid, {60, 20, 2}, {20, 20, 2}, 22)};
  SimulationOptions so;
  so.fixtures.push_back(
      std::make_shared<const Stock>(Stock::fromBlank("box:30,0,-10,40,40,5", kVoxel)));
  const SimRun r = simulate(box({0, 0, -10}, {25, 40, 0}), "flat:6", moves, kVoxel, so);
  const CollisionEvent* e = first(r.col, "fixture");
  ASSERT_NE(e, nullptr);
  EXPECT_EQ(e->line, 22);
  EXPECT_EQ(e->part, "flutes");
  EXPECT_EQ(countOf(r.col, "fixture"), 1u);
}

// A rapid that rises from beside a boss to above it: the straight path (LinuxCNC) clips the boss,
// the dogleg (Z up first, then XY) clears it.
TEST_F(VOXCAM_COLLISION_SUITE, DoglegRapidChangesWhatARapidClips) {
  const MoveList moves = {mv(MoveKind::Rapid, {0, 20, 30}, {0, 20, 1}, 3),
                          mv(MoveKind::Rapid, {0, 20, 1}, {20, 20, 4}, 4)};
  const Aabb boss = box({8, 15, -10}, {12, 25, 2});
  const SimRun straight = simulate(boss, "flat:6", moves, kVoxel);
  const CollisionEvent* e = first(straight.col, "rapid");
  ASSERT_NE(e, nullptr);
  EXPECT_EQ(e->line, 4);
  SimulationOptions so;
  so.rapidDogleg = true;
  const SimRun dogleg = simulate(boss, "flat:6", moves, kVoxel, so);
  EXPECT_EQ(countOf(dogleg.col, "rapid"), 0u);
  // And a downward rapid whose dogleg comes straight down onto the boss's edge: both clip it
  // there (the end pose is common), the dogleg's XY leg passes above.
  const MoveList down = {mv(MoveKind::Rapid, {0, 20, 30}, {0, 20, 10}, 3),
                         mv(MoveKind::Rapid, {0, 20, 10}, {6, 20, 0}, 4)};
  EXPECT_EQ(countOf(simulate(boss, "flat:6", down, kVoxel, so).col, "rapid"), 1u);
}

// The needed stick-out of a deep pocket without a collision: the tool plunges 25 mm with 30 mm of
// stick-out; with a horizon of 6 mm the top surface (5 mm under the nose) is seen: it needs 25.
TEST_F(VOXCAM_COLLISION_SUITE, NeededStickoutOfDeepPocket) {
  const MoveList moves = {mv(MoveKind::Rapid, {20, 20, 40}, {20, 20, 5}, 10),
                          mv(MoveKind::Feed, {20, 20, 5}, {20, 20, -25}, 11)};
  SimulationOptions so;
  so.collisionHorizonMm = 6;
  const SimRun r =
      simulate(box({0, 0, -30}, {40, 40, 0}),
               R"({"type": "flat", "D": 6, "flute": 15, "stickout": 30, "holder": "ER32"})", moves,
               kVoxel, so);
  EXPECT_EQ(r.col.count(), 0u);
  const ToolClearance& tc = r.col.perTool.at("T1");
  ASSERT_TRUE(tc.neededStickout.has_value());
  EXPECT_NEAR(*tc.neededStickout, 25.0, kTol);
  ASSERT_TRUE(tc.holder.has_value());
  EXPECT_NEAR(*tc.holder, 5.0, kTol);
}

// 4-axis: a cylinder of radius 10 about X, a holder whose nose stops 8 mm from the axis: 2 mm deep
// into the cylinder's top, the same at A = 0 and at A = 90° (the stock turns under the tool).
TEST_F(VOXCAM_COLLISION_SUITE, FourAxisHolderContactAtAnyAngle) {
  for (const double a : {0.0, 90.0}) {
    Move down = mv(MoveKind::Feed, {20, 0, 30}, {20, 0, 5}, 7);
    down.from[3] = down.to[3] = a;
    SimulationOptions so;
    so.backend = kBackend;
    so.progress = false;
    Stock stock = Stock::cylinderX(0, 40, 10, kVoxel);
    Simulation sim(stock, {{1, Cutter::parse(R"({"type": "flat", "D": 4, "flute": 2, "stickout": 3,
                                          "holder": [{"h": 20, "d": 30}]})")}},
                   so);
    sim.run(MoveList{down});
    sim.finish();
    const Collisions c = sim.collisions();
    const CollisionEvent* e = first(c, "holder");
    ASSERT_NE(e, nullptr) << a;
    EXPECT_EQ(e->line, 7);
    EXPECT_NEAR(e->depthMm, 2.0, kTol) << a;
    EXPECT_NEAR(*c.perTool.at("T1").neededStickout, 5.0, kTol) << a;
  }
}

// Travel events come from outside (the machine profile): counted in their class.
TEST(CollisionsJson, BlockHasEveryClassAndTakesTravel) {
  Collisions c;
  nlohmann::json j = c.toJson();
  EXPECT_EQ(j["count"], 0);
  for (const char* k : {"holder", "spindle", "shank", "neck", "rapid", "fixture", "travel"})
    EXPECT_EQ(j["by_class"][k], 0) << k;
  c.addTravel(7, "T1", Vec3d(1, 2, 3), "X beyond its limit");
  j = c.toJson();
  EXPECT_EQ(j["count"], 1);
  EXPECT_EQ(j["by_class"]["travel"], 1);
  EXPECT_EQ(j["events"][0]["line"], 7);
  EXPECT_EQ(j["events"][0]["class"], "travel");
}

}  // namespace
}  // namespace voxcam::simulator
