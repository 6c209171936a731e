// Cycle time against hand computations: constant-rate moves, arcs, G93, tool changes, dwells, and
// trapezoidal profiles with junction speeds (closed forms).
#include "gcode/cycle_time.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/errors.h"

using namespace voxcam;
using namespace voxcam::gcode;

namespace {

Move line(MoveKind k, Vec4d a, Vec4d b, double feed = 0, int tool = 1) {
  Move m;
  m.kind = k;
  m.from = a;
  m.to = b;
  m.feed = feed;
  m.tool = tool;
  return m;
}

}  // namespace

TEST(CycleTime, FeedAtF) {
  const CycleTime t = estimateCycleTime({line(MoveKind::Feed, {0, 0, 0, 0}, {100, 0, 0, 0}, 600)});
  EXPECT_NEAR(t.total_s, 10.0, 1e-12);
  EXPECT_NEAR(t.feed_s, 10.0, 1e-12);
  EXPECT_EQ(t.rapid_s, 0);
}

TEST(CycleTime, RapidIsAVectorRate) {
  MachineLimits lim;
  lim.rapidRate = 5000;
  // A 3-4-0 diagonal of 50 mm: 0.6 s; with A turning 90° at 3600°/min A limits it to 1.5 s.
  CycleTime t = estimateCycleTime({line(MoveKind::Rapid, {0, 0, 0, 0}, {30, 40, 0, 0})}, lim);
  EXPECT_NEAR(t.rapid_s, 0.6, 1e-12);
  t = estimateCycleTime({line(MoveKind::Rapid, {0, 0, 0, 0}, {30, 40, 0, 90})}, lim);
  EXPECT_NEAR(t.rapid_s, 1.5, 1e-12);
}

TEST(CycleTime, ArcByLengthAndG93AndAOnly) {
  Move a;
  a.kind = MoveKind::Arc;
  a.from = {10, 0, 0, 0};
  a.to = {0, 10, 0, 0};
  a.center = {0, 0, 0};
  a.feed = 600;
  a.tool = 1;
  // Quarter circle r = 10 at 10 mm/s: 5π/10 s.
  EXPECT_NEAR(estimateCycleTime({a}).feed_s, kPi / 2, 1e-12);
  // G93 F2 on a 10 mm move: the interpreter stores 20 mm/min -> 30 s.
  Move g = line(MoveKind::Feed, {0, 0, 0, 0}, {10, 0, 0, 45}, 20);
  g.inverseTime = true;
  MachineLimits lim;
  lim.maxFeed = 10;  // clamps only programmed feeds, not inverse time
  EXPECT_NEAR(estimateCycleTime({g}, lim).feed_s, 30, 1e-12);
  // A-only at F360 deg/min: 90° in 15 s.
  EXPECT_NEAR(estimateCycleTime({line(MoveKind::Feed, {0, 0, 0, 0}, {0, 0, 0, 90}, 360)}).feed_s,
              15, 1e-12);
  // maxFeed clamps a G94 feed: 100 mm at 10 mm/min max.
  EXPECT_NEAR(
      estimateCycleTime({line(MoveKind::Feed, {0, 0, 0, 0}, {100, 0, 0, 0}, 600)}, lim).feed_s, 600,
      1e-9);
}

TEST(CycleTime, ToolChangesDwellsPerTool) {
  MachineLimits lim;
  lim.toolChangeSeconds = 7;
  CycleTimeEstimator e(lim);
  e.onToolChange(1, 1);
  e.onMove(line(MoveKind::Feed, {0, 0, 0, 0}, {100, 0, 0, 0}, 600, 1));
  e.onDwell(2, 2.5);
  e.onToolChange(3, 2);
  e.onMove(line(MoveKind::Feed, {100, 0, 0, 0}, {100, 50, 0, 0}, 600, 2));
  const CycleTime t = e.finish();
  EXPECT_NEAR(t.toolChange_s, 14, 1e-12);
  EXPECT_NEAR(t.dwell_s, 2.5, 1e-12);
  EXPECT_NEAR(t.total_s, 14 + 2.5 + 10 + 5, 1e-12);
  EXPECT_NEAR(t.perTool_s.at(1), 7 + 10 + 2.5, 1e-12);
  EXPECT_NEAR(t.perTool_s.at(2), 7 + 5, 1e-12);
}

TEST(CycleTime, FeedWithoutRateIsAnError) {
  EXPECT_THROW(estimateCycleTime({line(MoveKind::Feed, {0, 0, 0, 0}, {1, 0, 0, 0}, 0)}),
               InputError);
}

TEST(CycleTime, TrapezoidSingleMove) {
  MachineLimits lim;
  lim.accel = 100;  // mm/s²
  // 6000 mm/min = 100 mm/s: accelerating to it takes 1 s over 50 mm.
  auto single = [&](double len) {
    return estimateCycleTime({line(MoveKind::Feed, {0, 0, 0, 0}, {len, 0, 0, 0}, 6000)}, lim)
        .total_s;
  };
  EXPECT_NEAR(single(100), 2.0, 1e-9);                             // exactly triangular
  EXPECT_NEAR(single(200), 3.0, 1e-9);                             // 1 s up, 1 s cruise, 1 s down
  EXPECT_NEAR(single(50), 2 * std::sqrt(100 * 50.0) / 100, 1e-9);  // triangle, peak √(aL)
}

TEST(CycleTime, CollinearJunctionKeepsSpeed) {
  MachineLimits lim;
  lim.accel = 100;
  const CycleTime t =
      estimateCycleTime({line(MoveKind::Feed, {0, 0, 0, 0}, {100, 0, 0, 0}, 6000),
                         line(MoveKind::Feed, {100, 0, 0, 0}, {200, 0, 0, 0}, 6000)},
                        lim);
  EXPECT_NEAR(t.total_s, 3.0, 1e-9);
  // Many short collinear segments stream through the bounded look-ahead: 1000 mm in 10 s + 1 s.
  CycleTimeEstimator e(lim);
  for (int i = 0; i < 10000; ++i) {
    e.onMove(line(MoveKind::Feed, {i * 0.1, 0, 0, 0}, {(i + 1) * 0.1, 0, 0, 0}, 6000));
  }
  EXPECT_NEAR(e.finish().total_s, 11.0, 1e-6);
}

TEST(CycleTime, RightAngleCornerSlowsDown) {
  MachineLimits lim;
  lim.accel = 100;
  lim.junctionDeviation = 0.01;
  const CycleTime t =
      estimateCycleTime({line(MoveKind::Feed, {0, 0, 0, 0}, {100, 0, 0, 0}, 6000),
                         line(MoveKind::Feed, {100, 0, 0, 0}, {100, 100, 0, 0}, 6000)},
                        lim);
  // grbl: sin(θ/2) = √½ for 90°, vj = √(a·δ·s/(1−s)).
  const double s = std::sqrt(0.5), a = 100, v = 100;
  const double vj = std::sqrt(a * 0.01 * s / (1 - s));
  const double dDec = (v * v - vj * vj) / (2 * a);
  const double seg = 1.0 + (v - vj) / a + (100 - 50 - dDec) / v;
  EXPECT_NEAR(t.total_s, 2 * seg, 1e-9);
  EXPECT_GT(t.total_s, 3.9);  // vs 3 s without the corner, 4 s with a full stop
  EXPECT_LT(t.total_s, 4.0);
  // A reversal stops: two full triangles.
  const CycleTime r = estimateCycleTime({line(MoveKind::Feed, {0, 0, 0, 0}, {100, 0, 0, 0}, 6000),
                                         line(MoveKind::Feed, {100, 0, 0, 0}, {0, 0, 0, 0}, 6000)},
                                        lim);
  EXPECT_NEAR(r.total_s, 4.0, 1e-9);
}
