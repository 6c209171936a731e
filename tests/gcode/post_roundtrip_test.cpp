// Round trip: a Toolpath posted for each dialect and read back by the interpreter gives the moves
// the post meant (postedMoves) within the rounding of the written words; arc fitting read back
// stays within its tolerance of the sampled circle.
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "gcode/arc.h"
#include "gcode/interpreter.h"
#include "gcode/post.h"

using namespace voxcam;
using namespace voxcam::gcode;

namespace {

Toolpath mixedPath() {
  Toolpath tp;
  tp.name = "roundtrip";
  tp.safeZ = 12.5;
  Operation a;
  a.name = "rough";
  a.tool = 3;
  a.toolSpec = "flat:8";
  a.feed = 1500;
  a.plungeFeed = 250;
  a.spindle = 9000;
  a.coolant = true;
  a.points.push_back({{1.2345678, -7.891234, 3, 0}, PointKind::Rapid});
  a.points.push_back({{1.2345678, -7.891234, -2.0000004, 0}, PointKind::Plunge});
  for (int i = 1; i <= 40; ++i) {
    const double t = i / 40.0;
    a.points.push_back({{1.2345678 + 30 * t, -7.891234 + 5 * std::sin(6 * t), -2 - 0.5 * t * t, 0},
                        PointKind::Feed});
  }
  a.points.push_back({{31.2345678, -7.891234, 4, 0}, PointKind::Rapid});
  a.points.push_back({{-10.5, 20.25, 4, 0}, PointKind::Rapid});
  a.points.push_back({{-10.5, 20.25, -1, 0}, PointKind::Plunge});
  a.points.push_back({{-0.0000001, 20.25, -1, 0}, PointKind::Feed});  // rounds to X0, never -0
  tp.operations.push_back(a);
  Operation r;
  r.name = "rotary finish";
  r.tool = 7;
  r.toolSpec = "ball:3";
  r.feed = 700;
  r.plungeFeed = 200;
  r.spindle = 15000;
  r.rotary = true;
  r.points.push_back({{0, 0, 11, 0}, PointKind::Rapid});
  r.points.push_back({{0, 0, 9.5, 0}, PointKind::Plunge});
  for (int i = 1; i <= 36; ++i) {
    r.points.push_back({{0.25 * i, 0, 9.5 - 0.01 * i, 10.0 * i}, PointKind::Feed});
  }
  r.points.push_back({{9, 0, 9.5, 360}, PointKind::Feed});
  r.points.push_back({{9, 0, 9.5, 400}, PointKind::Feed});  // A only
  r.points.push_back({{20, 0, 9.5, 400}, PointKind::Feed});
  tp.operations.push_back(r);
  return tp;
}

Dialect interpreterDialect(PostDialect d) {
  switch (d) {
    case PostDialect::LinuxCNC:
      return Dialect::LinuxCNC;
    case PostDialect::Grbl:
      return Dialect::Grbl;
    case PostDialect::Fanuc:
      return Dialect::Fanuc;
  }
  return Dialect::LinuxCNC;
}

const char* name(PostDialect d) {
  return d == PostDialect::LinuxCNC ? "linuxcnc" : d == PostDialect::Grbl ? "grbl" : "fanuc";
}

// Compares the interpreted program with the post's own moves: kinds, end points within tol
// (mm; A in degrees within tol too), feeds relative 1e-6 (+ rounding), tool and spindle.
void expectSameMoves(const MoveList& got, const MoveList& want, double tol, bool compareTool,
                     const std::string& what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  for (size_t i = 0; i < got.size(); ++i) {
    const Move& g = got[i];
    const Move& w = want[i];
    SCOPED_TRACE(what + " move " + std::to_string(i) + " line " + std::to_string(g.line));
    EXPECT_EQ(g.kind, w.kind);
    EXPECT_LE((g.to - w.to).cwiseAbs().maxCoeff(), tol);
    if (i > 0) {
      EXPECT_LE((g.from - w.from).cwiseAbs().maxCoeff(), tol);
    }
    if (w.kind != MoveKind::Rapid) {
      EXPECT_NEAR(g.feed, w.feed, 1e-6 * w.feed + 1e-6) << "feed";
      EXPECT_EQ(g.inverseTime, w.inverseTime);
    }
    if (compareTool) {
      EXPECT_EQ(g.tool, w.tool);
    }
    EXPECT_NEAR(g.spindle, w.spindle, 1e-9);
    if (w.kind == MoveKind::Arc) {
      EXPECT_EQ(g.plane, w.plane);
      EXPECT_EQ(g.cw, w.cw);
      EXPECT_LE((g.center.head<2>() - w.center.head<2>()).cwiseAbs().maxCoeff(), 2 * tol);
    }
  }
}

std::string post(const Toolpath& tp, const PostOptions& o) {
  std::ostringstream s;
  writeProgram(tp, o, s);
  return s.str();
}

}  // namespace

TEST(PostRoundTrip, AllDialectsWithin1e6) {
  for (PostDialect d : {PostDialect::LinuxCNC, PostDialect::Grbl, PostDialect::Fanuc}) {
    PostOptions o;
    o.dialect = d;
    o.decimals = 6;
    o.programName = "rt";
    const std::string text = post(mixedPath(), o);
    InterpreterOptions io;
    io.dialect = interpreterDialect(d);
    // grbl has no M6: a bare T selects only; LinuxCNC semantics leave the tool unknown.
    expectSameMoves(interpretString(text, io), postedMoves(mixedPath(), o), 1e-6,
                    d != PostDialect::Grbl, name(d));
  }
}

TEST(PostRoundTrip, InverseTimeAndInch) {
  PostOptions o;
  o.decimals = 6;
  o.inverseTimeRotary = true;
  const std::string text = post(mixedPath(), o);
  ASSERT_NE(text.find("G93"), std::string::npos);
  expectSameMoves(interpretString(text), postedMoves(mixedPath(), o), 1e-6, true, "g93");
  o.inverseTimeRotary = false;
  o.inch = true;
  // Half a unit of the 6th decimal in inches.
  expectSameMoves(interpretString(post(mixedPath(), o)), postedMoves(mixedPath(), o),
                  0.5e-6 * 25.4 + 1e-9, true, "inch");
}

TEST(PostRoundTrip, HeaderToolsAreRead) {
  PostOptions o;
  Interpreter in;
  std::istringstream s(post(mixedPath(), o));
  MoveCollector c;
  in.run(s, "rt.ngc", c);
  const auto& tools = in.headerTools();
  ASSERT_EQ(tools.count(3), 1u);
  ASSERT_EQ(tools.count(7), 1u);
  EXPECT_NEAR(tools.at(3).diameter, 8, 1e-12);
  EXPECT_NEAR(tools.at(3).cornerRadius, 0, 1e-12);
  EXPECT_NEAR(tools.at(7).diameter, 3, 1e-12);
  EXPECT_NEAR(tools.at(7).cornerRadius, 1.5, 1e-12);
}

TEST(PostRoundTrip, ArcFittingStaysWithinTolerance) {
  // Points on a circle (r = 25 about (4,-3)) and then a different circle the other way round.
  Toolpath tp;
  tp.safeZ = 5;
  Operation op;
  op.feed = 900;
  auto on = [](Vec2d c, double r, double deg) {
    return Vec2d(c + r * Vec2d(std::cos(degToRad(deg)), std::sin(degToRad(deg))));
  };
  const Vec2d c1(4, -3), c2 = c1 + Vec2d(25 + 10, 0);
  const double r1 = 25, r2 = 10;
  std::vector<Vec2d> samples;
  for (int i = 0; i <= 90; ++i) samples.push_back(on(c1, r1, 90 - i * 1.0));   // cw 90° -> 0°
  for (int i = 1; i <= 90; ++i) samples.push_back(on(c2, r2, 180 + i * 2.0));  // ccw 180° -> 360°
  op.points.push_back({{samples[0].x(), samples[0].y(), -1, 0}, PointKind::Plunge});
  for (size_t i = 1; i < samples.size(); ++i) {
    op.points.push_back({{samples[i].x(), samples[i].y(), -1, 0}, PointKind::Feed});
  }
  tp.operations.push_back(op);
  for (int decimals : {4, 3}) {
    SCOPED_TRACE("decimals " + std::to_string(decimals));
    PostOptions o;
    o.arcFitting = true;
    o.arcTolerance = 0.005;
    o.decimals = decimals;
    const std::string text = post(tp, o);
    const MoveList moves = interpretString(text);
    int arcs = 0;
    std::vector<Vec2d> path;  // the read-back program, linearised finely
    for (const Move& m : moves) {
      if (m.to.z() > -0.5 || m.from.z() > -0.5) continue;  // only the cut at Z-1
      if (m.kind == MoveKind::Arc) {
        ++arcs;
        if (path.empty()) path.push_back(m.from.head<2>());
        for (const Vec4d& p : linearizeArc(m, 1e-5)) path.push_back(p.head<2>());
      } else {
        if (path.empty()) path.push_back(m.from.head<2>());
        path.push_back(m.to.head<2>());
      }
    }
    EXPECT_GE(arcs, 2);
    EXPECT_LE(arcs, 4);
    // Every sample lies within tol of the read-back path, and every path vertex within tol of the
    // true circles (the union of the two arcs).
    auto distToPath = [&](const Vec2d& q) {
      double best = kInf;
      for (size_t i = 1; i < path.size(); ++i) {
        const Vec2d a = path[i - 1], b = path[i];
        const double t =
            std::clamp((q - a).dot(b - a) / std::max((b - a).squaredNorm(), 1e-30), 0.0, 1.0);
        best = std::min(best, (a + t * (b - a) - q).norm());
      }
      return best;
    };
    const double tol = o.arcTolerance + std::pow(10.0, -decimals);  // + the words' rounding
    for (const Vec2d& q : samples) EXPECT_LE(distToPath(q), tol);
    for (const Vec2d& p : path) {
      const double d = std::min(std::abs((p - c1).norm() - r1), std::abs((p - c2).norm() - r2));
      EXPECT_LE(d, tol);
    }
  }
}
