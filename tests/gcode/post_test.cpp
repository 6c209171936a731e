// Posts as text: header, units, dialect-specific tool changes, modal suppression, number format,
// arc fitting and inverse time checked on the posted moves (no interpreter needed).
#include "gcode/post.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "core/errors.h"
#include "gcode/arc.h"

namespace fs = std::filesystem;
using namespace voxcam;
using namespace voxcam::gcode;

namespace {

Toolpath simplePath() {
  Toolpath tp;
  tp.name = "demo";
  tp.safeZ = 5;
  Operation op;
  op.name = "rough";
  op.tool = 1;
  op.toolSpec = "ball:6";
  op.feed = 1200;
  op.plungeFeed = 300;
  op.spindle = 12000;
  op.coolant = true;
  op.points = {{{0, 0, 2, 0}, PointKind::Rapid},
               {{0, 0, -1, 0}, PointKind::Plunge},
               {{10, 0, -1, 0}, PointKind::Feed},
               {{10, -0.00001, -1, 0}, PointKind::Feed},  // rounds to Y0: dropped at 4 decimals
               {{10, 5, -1, 0}, PointKind::Feed},
               {{10, 5, 2, 0}, PointKind::Rapid}};
  tp.operations.push_back(op);
  Operation op2 = op;
  op2.name = "finish";
  op2.tool = 2;
  op2.toolSpec = "flat:10";
  op2.coolant = false;
  op2.feed = 800;
  op2.points = {{{20, 20, 1, 0}, PointKind::Rapid},
                {{20, 20, -2.5, 0}, PointKind::Plunge},
                {{30, 20, -2.5, 0}, PointKind::Feed}};
  tp.operations.push_back(op2);
  return tp;
}

std::string post(const Toolpath& tp, PostOptions o) {
  std::ostringstream s;
  writeProgram(tp, o, s);
  return s.str();
}

std::vector<std::string> lines(const std::string& s) {
  std::vector<std::string> v;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);) v.push_back(l);
  return v;
}

bool has(const std::string& text, const std::string& line) {
  for (const auto& l : lines(text)) {
    if (l == line) return true;
  }
  return false;
}

}  // namespace

TEST(Post, LinuxCncStructure) {
  PostOptions o;
  o.programName = "demo";
  const std::string g = post(simplePath(), o);
  const auto L = lines(g);
  ASSERT_GE(L.size(), 10u);
  EXPECT_EQ(L[0], "(demo)");
  EXPECT_EQ(L[1], "(T1 D=6 CR=3 - BALL END MILL)");
  EXPECT_EQ(L[2], "(T2 D=10 CR=0 - FLAT END MILL)");
  EXPECT_TRUE(has(g, "G21"));
  EXPECT_TRUE(has(g, "G90 G94 G17 G40 G49 G80"));
  EXPECT_TRUE(has(g, "T1 M6"));
  EXPECT_TRUE(has(g, "G43 H1"));
  EXPECT_TRUE(has(g, "S12000 M3"));
  EXPECT_TRUE(has(g, "M8"));
  EXPECT_TRUE(has(g, "G0 Z5"));        // safe retract before the first operation
  EXPECT_TRUE(has(g, "X0 Y0"));        // enter at the safe height, all XY named once
  EXPECT_TRUE(has(g, "G1 Z-1 F300"));  // plunge feed
  EXPECT_TRUE(has(g, "X10 F1200"));    // modal G1, feed changes
  EXPECT_TRUE(has(g, "Y5"));           // modal F and X suppressed
  EXPECT_TRUE(has(g, "T2 M6"));
  EXPECT_EQ(L[L.size() - 1], "M30");
  EXPECT_EQ(L[L.size() - 3], "M5");
  EXPECT_EQ(L[L.size() - 2], "M9");
  // No negative zero, no block naming nothing.
  EXPECT_EQ(g.find("-0 "), std::string::npos);
  EXPECT_EQ(std::regex_search(g, std::regex("-0(\\.0*)?( |$|\\n)")), false);
  for (const auto& l : L) EXPECT_FALSE(l.empty());
  // The 1e-5 mm step rounds away at 4 decimals: one Y word only between X10 and Y5.
  EXPECT_EQ(g.find("Y0\nY5"), std::string::npos);
}

TEST(Post, DecimalsAndNegativeZero) {
  Toolpath tp = simplePath();
  tp.operations[0].points[2].p = {12.345678, -0.00004, -1, 0};
  PostOptions o;
  o.decimals = 3;
  const std::string g = post(tp, o);
  EXPECT_NE(g.find("X12.346"), std::string::npos);
  EXPECT_EQ(g.find("-0"), std::string::npos);
  EXPECT_EQ(g.find("Y-0"), std::string::npos);
}

TEST(Post, GrblAndFanucDialects) {
  PostOptions o;
  o.dialect = PostDialect::Grbl;
  const std::string g = post(simplePath(), o);
  EXPECT_EQ(g.find("M6"), std::string::npos);
  EXPECT_EQ(g.find("G43"), std::string::npos);
  EXPECT_TRUE(has(g, "T1"));
  EXPECT_TRUE(has(g, "M0 (change to T2)"));
  o.dialect = PostDialect::Fanuc;
  o.programName = "1234";
  const std::string f = post(simplePath(), o);
  const auto L = lines(f);
  EXPECT_EQ(L.front(), "%");
  EXPECT_EQ(L[1], "O1234");
  EXPECT_EQ(L.back(), "%");
  EXPECT_EQ(L[L.size() - 2], "M30");
  EXPECT_TRUE(has(f, "T01 M06"));
  EXPECT_TRUE(has(f, "G43 H01"));
  EXPECT_TRUE(has(f, "X10. F1200."));  // Fanuc: always a decimal point
  o.programName = "my part";
  EXPECT_EQ(lines(post(simplePath(), o))[1], "O1000 (my part)");
}

TEST(Post, InchOutput) {
  PostOptions o;
  o.inch = true;
  const std::string g = post(simplePath(), o);
  EXPECT_TRUE(has(g, "G20"));
  EXPECT_FALSE(has(g, "G21"));
  EXPECT_TRUE(has(g, "X0.3937 F47.2441"));  // 10 mm, 1200 mm/min
}

TEST(Post, ToolHeaderComments) {
  EXPECT_EQ(toolHeaderComment(3, "bull:10:1"), "T3 D=10 CR=1 - BULL NOSE END MILL");
  EXPECT_EQ(toolHeaderComment(4, "vee:6:90"), "T4 D=6 CR=0 TAPER=45deg - CHAMFER MILL");
  EXPECT_EQ(toolHeaderComment(5, "ball:6.35:@25"), "T5 D=6.35 CR=3.175 - BALL END MILL");
  EXPECT_EQ(toolHeaderComment(6, "drill:5"), "T6 D=5 CR=0 TAPER=118deg - DRILL");
  EXPECT_EQ(toolHeaderComment(7, "weird"), "T7 - weird");
}

TEST(Post, BadOptionsAndInput) {
  PostOptions o;
  o.decimals = 12;
  std::ostringstream s;
  EXPECT_THROW(writeProgram(simplePath(), o, s), UsageError);
  o.decimals = 4;
  Toolpath tp = simplePath();
  tp.operations[0].feed = 0;
  EXPECT_THROW(writeProgram(tp, o, s), InputError);
  tp = simplePath();
  tp.operations[1].points[1].p.x() = std::nan("");
  EXPECT_THROW(writeProgram(tp, o, s), InputError);
}

TEST(Post, PostedMovesFollowTheText) {
  const MoveList m = postedMoves(simplePath(), PostOptions{});
  ASSERT_FALSE(m.empty());
  EXPECT_EQ(m.front().kind, MoveKind::Rapid);
  EXPECT_EQ(m.front().to, Vec4d(0, 0, 5, 0));  // retract first
  for (size_t i = 1; i < m.size(); ++i) EXPECT_EQ(m[i].from, m[i - 1].to);
  EXPECT_EQ(m.back().to.z(), 5);
  int plunges = 0;
  for (const Move& x : m) plunges += x.kind == MoveKind::Feed && x.feed == 300;
  EXPECT_EQ(plunges, 2);
}

TEST(Post, WriteFileAtomically) {
  namespace fs = std::filesystem;
  const fs::path dir =
      fs::temp_directory_path() /
      ("voxcam_post_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()));
  fs::create_directories(dir);
  const std::string path = (dir / "out.ngc").string();
  writeProgramFile(simplePath(), PostOptions{}, path);
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  EXPECT_EQ(ss.str(), post(simplePath(), PostOptions{}));
  for (const auto& e : fs::directory_iterator(dir)) EXPECT_EQ(e.path().filename(), "out.ngc");
  // A missing folder is bad input (exit 2, core/file_io.h), named in the message.
  EXPECT_THROW(writeProgramFile(simplePath(), PostOptions{}, (dir / "missing" / "x.ngc").string()),
               InputError);
  fs::remove_all(dir);
}

namespace {

// A circle of radius r about c sampled every `stepDeg`, at constant Z, as feed points.
Toolpath circlePath(Vec2d c, double r, double fromDeg, double toDeg, double stepDeg) {
  Toolpath tp;
  tp.safeZ = 5;
  Operation op;
  op.tool = 1;
  op.feed = 1000;
  const double z = -1;
  op.points.push_back(
      {{c.x() + r * std::cos(degToRad(fromDeg)), c.y() + r * std::sin(degToRad(fromDeg)), z, 0},
       PointKind::Plunge});
  const int n = static_cast<int>(std::round(std::abs(toDeg - fromDeg) / stepDeg));
  for (int i = 1; i <= n; ++i) {
    const double a = degToRad(fromDeg + (toDeg - fromDeg) * i / n);
    op.points.push_back(
        {{c.x() + r * std::cos(a), c.y() + r * std::sin(a), z, 0}, PointKind::Feed});
  }
  op.points.push_back({{0, 0, 5, 0}, PointKind::Rapid});
  tp.operations.push_back(op);
  return tp;
}

// The golden files' program: simplePath, a fitted circle and a rotary move, two tools.
Toolpath goldenPath() {
  Toolpath tp = simplePath();
  Toolpath c = circlePath(Vec2d(3, -2), 20, 0, 180, 2);
  c.operations[0].name = "circle";
  c.operations[0].tool = 2;
  c.operations[0].toolSpec = "flat:10";
  tp.operations.push_back(c.operations[0]);
  Operation r;
  r.name = "rotary";
  r.tool = 2;
  r.toolSpec = "flat:10";
  r.rotary = true;
  r.feed = 500;
  r.points = {{{0, 0, 8, 0}, PointKind::Rapid},
              {{5, 0, 8, 45}, PointKind::Feed},
              {{10, 0, 8, 45}, PointKind::Feed}};
  tp.operations.push_back(r);
  return tp;
}

}  // namespace

TEST(Post, ArcFittingFindsTheCircle) {
  const Vec2d c(3, -2);
  const double r = 20;
  PostOptions o;
  o.arcFitting = true;
  o.arcTolerance = 0.005;
  // ccw 0..270° in 2° steps: chord sagitta r(1-cos 1°) = 0.003 < tol, one G3.
  const MoveList m = postedMoves(circlePath(c, r, 0, 270, 2), o);
  int arcs = 0;
  for (const Move& x : m) {
    if (x.kind != MoveKind::Arc) continue;
    ++arcs;
    EXPECT_FALSE(x.cw);
    EXPECT_NEAR((x.center.head<2>() - c).norm(), 0, 1e-6);
    EXPECT_NEAR(arcSweep(x), degToRad(270), 1e-9);
  }
  EXPECT_EQ(arcs, 1);
  const std::string g = post(circlePath(c, r, 0, 270, 2), o);
  EXPECT_NE(g.find("G3 "), std::string::npos);
  // cw direction.
  const MoveList m2 = postedMoves(circlePath(c, r, 90, -90, 2), o);
  int cwArcs = 0;
  for (const Move& x : m2) cwArcs += x.kind == MoveKind::Arc && x.cw;
  EXPECT_EQ(cwArcs, 1);
  // Too coarse for the tolerance (sagitta of 10° steps = 0.076 mm): lines stay lines.
  const MoveList m3 = postedMoves(circlePath(c, r, 0, 90, 10), o);
  for (const Move& x : m3) EXPECT_NE(x.kind, MoveKind::Arc);
}

TEST(Post, ArcFittingRejectsNonCircles) {
  // A zig-zag and a square: no arc may be fitted.
  Toolpath tp;
  Operation op;
  op.points.push_back({{0, 0, -1, 0}, PointKind::Plunge});
  for (int i = 1; i < 50; ++i)
    op.points.push_back({{i * 1.0, (i % 2) * 0.5, -1, 0}, PointKind::Feed});
  for (Vec2d p : {Vec2d(49, 10), Vec2d(0, 10), Vec2d(0, 0)})
    op.points.push_back({{p.x(), p.y(), -1, 0}, PointKind::Feed});
  tp.operations.push_back(op);
  PostOptions o;
  o.arcFitting = true;
  for (const Move& x : postedMoves(tp, o)) EXPECT_NE(x.kind, MoveKind::Arc);
}

TEST(Post, InverseTimeForRotaryMoves) {
  Toolpath tp;
  Operation op;
  op.rotary = true;
  op.feed = 600;
  // Tip at radius 10 from the A axis (X): a 90° turn moving 10 mm along X.
  op.points = {{{0, 0, 10, 0}, PointKind::Rapid},
               {{10, 0, 10, 90}, PointKind::Feed},
               {{20, 0, 10, 90}, PointKind::Feed}};
  tp.operations.push_back(op);
  tp.safeZ = 10;
  PostOptions o;
  o.inverseTimeRotary = true;
  const std::string g = post(tp, o);
  const double L = std::hypot(10.0, kPi / 2 * 10);  // 18.62 mm
  const double F = 600 / L;                         // 1/min
  // G93 F with at least 6 significant digits.
  std::smatch sm;
  ASSERT_TRUE(std::regex_search(g, sm, std::regex("\nG93 G1 X10 A90 F([0-9.]+)\n"))) << g;
  EXPECT_NEAR(std::stod(sm[1]), F, 1e-5 * F);
  EXPECT_TRUE(has(g, "G94 X20 F600")) << g;  // back to G94, F stated again
  const MoveList m = postedMoves(tp, o);
  bool found = false;
  for (const Move& x : m) {
    if (!x.inverseTime) continue;
    found = true;
    EXPECT_NEAR(x.feed, 10 * F, 1e-9);  // LinuxCNC's equivalent: XYZ length over the time
  }
  EXPECT_TRUE(found);
  // Ending on a G93 move: the footer restores G94 before M5.
  tp.operations[0].points.pop_back();
  const std::string tail = post(tp, o);
  EXPECT_NE(tail.find("\nG94\nM5\n"), std::string::npos) << tail;
}

// Golden files: the three dialects of one program with arcs, G93 and two tools, byte for byte.
// VOXCAM_UPDATE_GOLDEN=1 rewrites them (inspect the diff before committing).
TEST(Post, GoldenPrograms) {
  const Toolpath tp = goldenPath();
  const fs::path dir = fs::path(VOXCAM_TEST_DATA).parent_path() / "gcode" / "golden";
  for (PostDialect d : {PostDialect::LinuxCNC, PostDialect::Grbl, PostDialect::Fanuc}) {
    PostOptions o;
    o.dialect = d;
    o.programName = "golden";
    o.arcFitting = true;
    o.inverseTimeRotary = true;
    const std::string name = d == PostDialect::LinuxCNC ? "post_linuxcnc.ngc"
                             : d == PostDialect::Grbl   ? "post_grbl.nc"
                                                        : "post_fanuc.nc";
    const std::string text = post(tp, o);
    if (const char* u = std::getenv("VOXCAM_UPDATE_GOLDEN"); u && *u == '1') {
      fs::create_directories(dir);
      std::ofstream(dir / name, std::ios::binary) << text;
    }
    std::ifstream f(dir / name, std::ios::binary);
    ASSERT_TRUE(f) << "missing golden file " << (dir / name);
    std::stringstream want;
    want << f.rdbuf();
    EXPECT_EQ(text, want.str()) << name;
  }
}

// G94 and only A turns: F is written in deg/min (the surface speed at the tip's radius), the same
// number in mm and inch programs, and the interpreter reads it back as deg/min.
TEST(Post, RotaryOnlyFeedIsDegreesPerMinute) {
  Toolpath tp;
  tp.safeZ = 15;
  Operation op;
  op.rotary = true;
  op.feed = 600;
  op.points = {{{0, 0, 10, 0}, PointKind::Rapid},
               {{0, 0, 10, 90}, PointKind::Feed},
               {{5, 0, 10, 90}, PointKind::Feed}};
  tp.operations.push_back(op);
  const double degPerMin = 600.0 / (kPi / 180.0 * 10.0);  // 3437.7468 deg/min at R = 10
  for (bool inch : {false, true}) {
    PostOptions o;
    o.inch = inch;
    const std::string text = post(tp, o);
    EXPECT_NE(text.find("A90 F3437.7468"), std::string::npos) << text;
    bool sawRotary = false;
    for (const Move& m : postedMoves(tp, o)) {
      if (m.kind == MoveKind::Feed && m.to[3] != m.from[3]) {
        EXPECT_NEAR(m.feed, degPerMin, 1e-9);
        sawRotary = true;
      } else if (m.kind == MoveKind::Feed) {
        EXPECT_NEAR(m.feed, 600, 1e-9);  // the next XYZ move restates F in length units
      }
    }
    EXPECT_TRUE(sawRotary);
  }
}

// The writer cuts the items into chunks written in parallel, each from the state it finds by
// looking back (post.cpp): every cut must give the one-pass text byte for byte — the golden
// program (two tools, arcs, G93 in and out, a retract), each dialect, inch and mm, cut after
// every item and at odd sizes, and a 50k-point program across the default chunk size.
TEST(Post, ChunkedWritingEqualsOnePass) {
  Toolpath tp = goldenPath();
  Operation& r = tp.operations.back();  // the rotary move, on a third tool and longer
  r.tool = 3;
  r.toolSpec = "flat:4";
  r.points.push_back({{10, 0, 8, 90}, PointKind::Feed});
  r.points.push_back({{10, 0, 8.5, 90}, PointKind::Rapid});
  r.points.push_back({{12, 1, 8, 120}, PointKind::Feed});
  tp.operations.push_back(simplePath().operations[0]);  // back to tool 1
  auto withChunk = [&](const Toolpath& t, PostOptions o, size_t chunk) {
    o.chunkItems = chunk;
    return post(t, o);
  };
  for (PostDialect d : {PostDialect::LinuxCNC, PostDialect::Grbl, PostDialect::Fanuc})
    for (bool inch : {false, true}) {
      PostOptions o;
      o.dialect = d;
      o.inch = inch;
      o.arcFitting = true;
      o.inverseTimeRotary = true;
      const std::string one = withChunk(tp, o, 1000000000);
      EXPECT_GT(lines(one).size(), 40u);
      for (size_t k : {1, 2, 3, 5, 7, 64})
        EXPECT_EQ(withChunk(tp, o, k), one) << "chunk " << k << " dialect " << int(d);
    }
  // Across the default chunk: a long raster (rows with plunges, repeated values and rapids).
  Toolpath big;
  Operation op;
  op.name = "finish";
  for (int i = 0; i < 50000; ++i) {
    const int row = i / 500, k = i % 500;
    const double x = 0.1 * (row % 2 ? 499 - k : k), y = 0.3 * row;
    const double z = std::round(20 * std::sin(0.05 * x + 0.1 * y)) / 20;  // many repeats
    op.points.push_back({{x, y, z, 0}, k == 0 ? PointKind::Plunge : PointKind::Feed});
    if (k == 499) op.points.push_back({{x, y, 5, 0}, PointKind::Rapid});
  }
  big.operations.push_back(op);
  const std::string one = withChunk(big, PostOptions{}, 1000000000);
  EXPECT_EQ(withChunk(big, PostOptions{}, 0), one);  // automatic
  EXPECT_EQ(withChunk(big, PostOptions{}, 333), one);
}

// programText is writeProgram into one string: the same bytes, whatever the chunking (header,
// every chunk and the footer in place), on every dialect.
TEST(Post, ProgramTextEqualsWriteProgram) {
  Toolpath tp = goldenPath();
  tp.operations.push_back(simplePath().operations[0]);
  for (PostDialect d : {PostDialect::LinuxCNC, PostDialect::Grbl, PostDialect::Fanuc})
    for (size_t chunk : {1, 3, 1000000000}) {
      PostOptions o;
      o.dialect = d;
      o.arcFitting = d != PostDialect::Grbl;
      o.programName = "1234";
      o.chunkItems = chunk;
      const std::string text = programText(tp, o);
      const std::string streamed = post(tp, o);
      EXPECT_GT(lines(text).size(), 20u);
      EXPECT_TRUE(text == streamed) << "chunk " << chunk << " dialect " << int(d);
    }
}

// The post's parallel point loop (no arc fitting: the points written are those whose text
// differs from the point before) gives the serial loop's program: rasters with plunges, rapids,
// values that round together at 4 decimals (below and across the point's last digit), A turns
// with and without G93, inch, every dialect.
TEST(Post, ParallelBuildEqualsSerial) {
  Toolpath tp;
  Operation op;
  op.name = "finish";
  op.feed = 900;
  op.plungeFeed = 250;
  for (int i = 0; i < 60000; ++i) {
    const int row = i / 600, k = i % 600;
    const double x = 0.05 * (row % 2 ? 599 - k : k), y = 0.25 * row;
    // z repeats in runs and steps by amounts below, at and across the rounding of the words.
    const double z = 3 + std::round(8 * std::sin(0.07 * x + 0.1 * y)) / 8 + (k % 7) * 0.00002;
    const double a = (row % 5 == 0) ? 0.01 * k : 0.0;
    op.points.push_back({{x, y, z, a}, k == 0 ? PointKind::Plunge : PointKind::Feed});
    if (k % 97 == 0) op.points.push_back({{x, y, z, a}, PointKind::Feed});  // a duplicate
    if (k == 599) op.points.push_back({{x, y, 8, a}, PointKind::Rapid});
  }
  tp.operations.push_back(op);
  op.name = "second";
  op.tool = 2;
  op.points.resize(20000);
  tp.operations.push_back(op);
  const auto build = [&](PostOptions o, bool serial) {
    o.serialBuild = serial;
    return post(tp, o);
  };
  for (PostDialect d : {PostDialect::LinuxCNC, PostDialect::Grbl, PostDialect::Fanuc})
    for (bool inch : {false, true})
      for (bool g93 : {false, true}) {
        PostOptions o;
        o.dialect = d;
        o.inch = inch;
        o.inverseTimeRotary = g93;
        const std::string serial = build(o, true);
        // Points were skipped (the duplicates and repeated words): the test sees the skipping.
        EXPECT_LT(lines(serial).size(), 80000u);
        EXPECT_GT(lines(serial).size(), 40000u);
        // Compared line by line: gtest's diff of two 60k-line strings would exhaust memory.
        const auto a = lines(build(o, false)), b = lines(serial);
        ASSERT_EQ(a.size(), b.size()) << "dialect " << int(d) << " inch " << inch << " G93 " << g93;
        for (size_t k = 0; k < a.size(); ++k)
          ASSERT_EQ(a[k], b[k]) << "line " << k << " dialect " << int(d) << " inch " << inch
                                << " G93 " << g93;
      }
  // The moves too (postedMoves runs the same builder).
  PostOptions serialOpts;
  serialOpts.serialBuild = true;
  const MoveList serialMoves = postedMoves(tp, serialOpts);
  const MoveList moves = postedMoves(tp, PostOptions{});
  ASSERT_EQ(moves.size(), serialMoves.size());
  for (size_t k = 0; k < moves.size(); ++k) {
    ASSERT_EQ(moves[k].from, serialMoves[k].from) << k;
    ASSERT_EQ(moves[k].to, serialMoves[k].to) << k;
    ASSERT_EQ(moves[k].feed, serialMoves[k].feed) << k;
    ASSERT_EQ(moves[k].kind, serialMoves[k].kind) << k;
    ASSERT_EQ(moves[k].inverseTime, serialMoves[k].inverseTime) << k;
  }
}
