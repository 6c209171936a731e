// Modal features of the interpreter, each against moves written out by hand from LinuxCNC's
// documented behaviour (and interp_cycles.cc / interp_arc.cc for cycles and arcs).
#include "gcode/interpreter.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <streambuf>
#include <unistd.h>

#include "core/errors.h"
#include "gcode/moves_jsonl.h"

using namespace voxcam;
using namespace voxcam::gcode;

namespace {

struct Recorder : MoveSink {
  MoveList moves;
  std::vector<std::pair<int, int>> toolChanges;
  std::vector<double> dwells;
  void onMove(const Move& m) override { moves.push_back(m); }
  void onToolChange(int line, int tool) override { toolChanges.emplace_back(line, tool); }
  void onDwell(int, double s) override { dwells.push_back(s); }
};

std::vector<Diagnostic> gWarnings;

Recorder runProgram(const std::string& text, InterpreterOptions o = {}) {
  gWarnings.clear();
  o.onWarning = [](const Diagnostic& d) { gWarnings.push_back(d); };
  Interpreter interp(o);
  Recorder r;
  std::istringstream in(text);
  interp.run(in, "t.ngc", r);
  return r;
}

MoveList movesOf(const std::string& text, InterpreterOptions o = {}) {
  return runProgram(text, o).moves;
}

// The error an program raises (message and location).
InputError errorOf(const std::string& text, InterpreterOptions o = {}) {
  try {
    runProgram(text, o);
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "expected an InputError for:\n" << text;
  return InputError("none");
}

constexpr double kTol = 1e-9;

void expectAt(const Move& m, MoveKind kind, double x, double y, double z, double a = 0) {
  EXPECT_EQ(int(m.kind), int(kind)) << "line " << m.line;
  EXPECT_NEAR(m.to[0], x, kTol) << "line " << m.line;
  EXPECT_NEAR(m.to[1], y, kTol) << "line " << m.line;
  EXPECT_NEAR(m.to[2], z, kTol) << "line " << m.line;
  EXPECT_NEAR(m.to[3], a, kTol) << "line " << m.line;
}

void expectCenter(const Move& m, double x, double y, double z) {
  EXPECT_NEAR(m.center[0], x, 1e-9);
  EXPECT_NEAR(m.center[1], y, 1e-9);
  EXPECT_NEAR(m.center[2], z, 1e-9);
}

}  // namespace

TEST(Interpreter, StartStateAndFirstMove) {
  auto m = movesOf("G0 X1 Y2 Z3\nG0 X4\nM2\n");
  ASSERT_EQ(m.size(), 2u);
  EXPECT_TRUE(m[0].fromUnknown);
  EXPECT_FALSE(m[1].fromUnknown);
  EXPECT_EQ(m[0].from, Vec4d::Zero());
  EXPECT_EQ(m[0].line, 1);
  EXPECT_EQ(m[1].from, Vec4d(1, 2, 3, 0));
  InterpreterOptions o;
  o.startPosition = Vec4d(0, 0, 50, 0);
  auto s = movesOf("G0 X1\nM2\n", o);
  EXPECT_EQ(s[0].from, Vec4d(0, 0, 50, 0));
  expectAt(s[0], MoveKind::Rapid, 1, 0, 50);
}

TEST(Interpreter, IncrementalG91) {
  auto m = movesOf("G21 G90 G0 X1 Y1\nG91 G1 X2 Y-1 F100\nG1 Z-3\nM2\n");
  ASSERT_EQ(m.size(), 3u);
  expectAt(m[0], MoveKind::Rapid, 1, 1, 0);
  expectAt(m[1], MoveKind::Feed, 3, 0, 0);
  expectAt(m[2], MoveKind::Feed, 3, 0, -3);
  EXPECT_DOUBLE_EQ(m[2].feed, 100);
  EXPECT_DOUBLE_EQ(m[0].feed, 0);  // rapids carry feed 0
}

TEST(Interpreter, InchConvertedToMm) {
  auto m = movesOf("G20 G0 X1 Y2 Z0.5\nG1 X2 F10\nG0 A90\nM2\n");
  ASSERT_EQ(m.size(), 3u);
  expectAt(m[0], MoveKind::Rapid, 25.4, 50.8, 12.7);
  expectAt(m[1], MoveKind::Feed, 50.8, 50.8, 12.7);
  EXPECT_NEAR(m[1].feed, 254.0, 1e-12);
  expectAt(m[2], MoveKind::Rapid, 50.8, 50.8, 12.7, 90);  // degrees are not converted
  InterpreterOptions o;
  o.defaultUnits = Units::Inch;  // Estlcam: no G20/G21 in the file
  auto e = movesOf("G0 X1\nM2\n", o);
  expectAt(e[0], MoveKind::Rapid, 25.4, 0, 0);
}

TEST(Interpreter, ArcsIjAndFullCircle) {
  auto m = movesOf(
      "G0 X0 Y0\nG2 X10 Y0 I5 J0 F100\nG3 X10 Y0 I-5\nG3 X10 Y0 I-5 P3\nG90.1 G2 X0 Y0 I5 J0\nM2\n");
  ASSERT_EQ(m.size(), 5u);
  expectAt(m[1], MoveKind::Arc, 10, 0, 0);
  expectCenter(m[1], 5, 0, 0);
  EXPECT_TRUE(m[1].cw);
  EXPECT_EQ(m[1].plane, Plane::XY);
  EXPECT_EQ(m[1].turns, 0);
  expectCenter(m[2], 5, 0, 0);  // full circle: start == end
  EXPECT_FALSE(m[2].cw);
  EXPECT_EQ(m[3].turns, 2);     // P3: two extra turns
  expectCenter(m[4], 5, 0, 0);  // G90.1 absolute centre
  expectAt(m[4], MoveKind::Arc, 0, 0, 0);
}

TEST(Interpreter, ArcsRFormat) {
  // From (0,0) to (10,10), r = 10: the short arc's centre is (10,0), the long one's (0,10).
  auto m = movesOf("G0 X0 Y0\nG2 X10 Y10 R10 F100\nG0 X0 Y0\nG2 X10 Y10 R-10\nG0 X0 Y0\n"
                   "G3 X10 Y0 R5\nM2\n");
  ASSERT_EQ(m.size(), 6u);
  expectCenter(m[1], 10, 0, 0);
  expectCenter(m[3], 0, 10, 0);
  expectCenter(m[5], 5, 0, 0);
  InputError e = errorOf("G0 X0 Y0\nG2 X0 Y0 R5 F100\nM2\n");
  EXPECT_EQ(e.location().line, 2);
  EXPECT_NE(std::string(e.what()).find("full circle"), std::string::npos);
  EXPECT_EQ(errorOf("G0 X0 Y0\nG2 X30 Y0 R5 F100\nM2\n").location().line, 2);  // too small
}

TEST(Interpreter, HelixAndOtherPlanes) {
  auto m = movesOf(
      "G0 X0 Y0 Z0\nG17 G3 X0 Y0 Z-1 I5 J0 F100\n"
      "G0 X0 Y0 Z0\nG18 G2 X10 Z0 I5 K0\n"
      "G0 X0 Y0 Z0\nG19 G3 Y10 Z0 J5 K0\n"
      "G0 X0 Y0 Z0\nG18 G3 X0 Z0 Y7 K5\nM2\n");
  ASSERT_EQ(m.size(), 8u);
  expectAt(m[1], MoveKind::Arc, 0, 0, -1);
  expectCenter(m[1], 5, 0, 0);  // the normal coordinate is the start's
  EXPECT_EQ(m[3].plane, Plane::ZX);
  EXPECT_TRUE(m[3].cw);
  expectCenter(m[3], 5, 0, 0);
  EXPECT_EQ(m[5].plane, Plane::YZ);
  EXPECT_FALSE(m[5].cw);
  expectCenter(m[5], 0, 5, 0);
  expectAt(m[7], MoveKind::Arc, 0, 7, 0);  // helix along Y in G18
  expectCenter(m[7], 0, 0, 5);
}

TEST(Interpreter, WorkOffsetsG10G54G59) {
  auto m = movesOf(
      "G10 L2 P2 X10 Y20 Z0\nG55 G0 X1 Y1 Z1\nG54 G0 X1 Y1\nG10 L20 P1 X0 Y0\nG0 X5 Y5\n"
      "G59.3 G0 X0\nG10 L2 P9 X-3\nG0 X0\nM2\n");
  ASSERT_EQ(m.size(), 5u);
  expectAt(m[0], MoveKind::Rapid, 11, 21, 1);
  expectAt(m[1], MoveKind::Rapid, 1, 1, 1);
  expectAt(m[2], MoveKind::Rapid, 6, 6, 1);  // L20 made (1,1) the G54 origin
  expectAt(m[3], MoveKind::Rapid, 0, 6, 1);
  expectAt(m[4], MoveKind::Rapid, -3, 6, 1);
}

TEST(Interpreter, G92AndG53) {
  auto m = movesOf(
      "G0 X10 Y10\nG92 X0 Y0\nG0 X5 Y5\nG53 G0 X1\nG92.1\nG0 X5 Y5\n"
      "G10 L2 P1 X100\nG0 X0\nG53 G0 X5\nM2\n");
  ASSERT_EQ(m.size(), 6u);
  expectAt(m[1], MoveKind::Rapid, 15, 15, 0);
  expectAt(m[2], MoveKind::Rapid, 1, 15, 0);  // machine coordinates
  expectAt(m[3], MoveKind::Rapid, 5, 5, 0);
  expectAt(m[4], MoveKind::Rapid, 100, 5, 0);
  expectAt(m[5], MoveKind::Rapid, 5, 5, 0);
}

TEST(Interpreter, G28G30) {
  auto m = movesOf(
      "#5161=1 #5162=2 #5163=3\nG0 X10 Y10 Z10\nG28 Z20\nG28\nG0 X4 Y4 Z4\nG91 G28 Z0\n"
      "G90 #5181=-1\nG30 X7\nM2\n");
  ASSERT_EQ(m.size(), 10u);
  expectAt(m[1], MoveKind::Rapid, 10, 10, 20);  // intermediate point
  expectAt(m[2], MoveKind::Rapid, 10, 10, 3);   // only Z goes home
  expectAt(m[3], MoveKind::Rapid, 10, 10, 3);   // no axes: intermediate = current
  expectAt(m[4], MoveKind::Rapid, 1, 2, 3);     // then all axes home
  expectAt(m[6], MoveKind::Rapid, 4, 4, 4);     // G91 Z0: intermediate is here
  expectAt(m[7], MoveKind::Rapid, 4, 4, 3);
  expectAt(m[8], MoveKind::Rapid, 7, 4, 3);
  expectAt(m[9], MoveKind::Rapid, -1, 4, 3);
}

TEST(Interpreter, CannedG81G98VersusG99) {
  auto o = movesOf("G0 X0 Y0 Z10\nG98 G81 X5 Y5 Z-2 R1 F100\nX10\nG80\nM2\n");
  ASSERT_EQ(o.size(), 9u);
  expectAt(o[1], MoveKind::Rapid, 5, 5, 10);
  expectAt(o[2], MoveKind::Rapid, 5, 5, 1);
  expectAt(o[3], MoveKind::Feed, 5, 5, -2);
  expectAt(o[4], MoveKind::Rapid, 5, 5, 10);  // G98: back to the old Z
  expectAt(o[5], MoveKind::Rapid, 10, 5, 10);
  expectAt(o[6], MoveKind::Rapid, 10, 5, 1);
  expectAt(o[7], MoveKind::Feed, 10, 5, -2);
  expectAt(o[8], MoveKind::Rapid, 10, 5, 10);
  auto r = movesOf("G0 X0 Y0 Z10\nG99 G81 X5 Y5 Z-2 R1 F100\nX10\nG80\nM2\n");
  ASSERT_EQ(r.size(), 8u);
  expectAt(r[4], MoveKind::Rapid, 5, 5, 1);   // G99: back to R
  expectAt(r[5], MoveKind::Rapid, 10, 5, 1);
  expectAt(r[6], MoveKind::Feed, 10, 5, -2);  // already at R: no second rapid
  expectAt(r[7], MoveKind::Rapid, 10, 5, 1);
  for (const Move& mv : r) EXPECT_EQ(mv.line, mv.to[0] == 10 ? 3 : (mv.to[2] == 10 && mv.to[0] == 0 ? 1 : 2));
}

TEST(Interpreter, CannedG83AndG73Pecks) {
  // Q1.5 from R1 to Z-3: pecks at -0.5 and -2, then the bottom; clearance 0.254 mm (0.010 in).
  auto p = movesOf("G0 X0 Y0 Z5\nG98 G83 X1 Y1 Z-3 R1 Q1.5 F100\nG80\nM2\n");
  const double z[] = {5, 1, -0.5, 1, -0.246, -2, 1, -1.746, -3, 5};
  const MoveKind k[] = {MoveKind::Rapid, MoveKind::Rapid, MoveKind::Feed, MoveKind::Rapid,
                        MoveKind::Rapid, MoveKind::Feed,  MoveKind::Rapid, MoveKind::Rapid,
                        MoveKind::Feed,  MoveKind::Rapid};
  ASSERT_EQ(p.size(), 11u);
  for (int i = 0; i < 10; ++i) expectAt(p[size_t(i + 1)], k[i], 1, 1, z[i]);
  auto c = movesOf("G0 X0 Y0 Z5\nG98 G73 X1 Y1 Z-3 R1 Q1.5 F100\nG80\nM2\n");
  const double zc[] = {5, 1, -0.5, -0.246, -2, -1.746, -3, 5};
  ASSERT_EQ(c.size(), 9u);
  for (int i = 0; i < 8; ++i) EXPECT_NEAR(c[size_t(i + 1)].to[2], zc[i], kTol) << i;
  auto inch = movesOf("G20 G0 X0 Y0 Z0.2\nG99 G73 X0 Y0 Z-0.1 R0.1 Q0.15 F10\nM2\n");
  // R 0.1 in; peck to -0.05 in, chip break up 0.010 in to -0.04 in, bottom -0.1 in, back to R.
  ASSERT_EQ(inch.size(), 7u);
  EXPECT_NEAR(inch[3].to[2], -0.05 * 25.4, 1e-9);
  EXPECT_NEAR(inch[4].to[2], -0.04 * 25.4, 1e-9);
  EXPECT_NEAR(inch[5].to[2], -0.1 * 25.4, 1e-9);
  EXPECT_NEAR(inch[6].to[2], 0.1 * 25.4, 1e-9);
}

TEST(Interpreter, CannedIncrementalRepeats) {
  // G91: R is relative to the start Z (5 - 4 = 1), Z relative to R (1 - 3 = -2).
  auto m = movesOf("G0 X0 Y0 Z5\nG91 G81 X2 Y0 Z-3 R-4 L3 F100\nM2\n");
  ASSERT_EQ(m.size(), 11u);
  expectAt(m[1], MoveKind::Rapid, 2, 0, 5);
  expectAt(m[2], MoveKind::Rapid, 2, 0, 1);
  expectAt(m[3], MoveKind::Feed, 2, 0, -2);
  expectAt(m[4], MoveKind::Rapid, 2, 0, 1);
  expectAt(m[5], MoveKind::Rapid, 4, 0, 1);
  expectAt(m[6], MoveKind::Feed, 4, 0, -2);
  expectAt(m[10], MoveKind::Rapid, 6, 0, 1);
}

TEST(Interpreter, InverseTimeG93) {
  auto m = movesOf("G0 X0 Y0 Z0\nG93 G1 X10 F2\nG1 X10 Y10 Z0 A90 F4\nG94 G1 X0 F300\nM2\n");
  ASSERT_EQ(m.size(), 4u);
  EXPECT_TRUE(m[1].inverseTime);
  EXPECT_NEAR(m[1].feed, 20.0, 1e-12);  // 10 mm in 1/2 min
  EXPECT_NEAR(m[2].feed, 40.0, 1e-12);  // linear length 10 mm, F4
  EXPECT_FALSE(m[3].inverseTime);
  EXPECT_NEAR(m[3].feed, 300, 1e-12);
  EXPECT_EQ(errorOf("G93 G1 X10 F2\nG1 X20\nM2\n").location().line, 2);
}

TEST(Interpreter, ToolChangeLengthOffsetDwellSpindle) {
  InterpreterOptions o;
  ToolDef t;
  t.number = 2;
  t.lengthOffset = 50;
  o.toolTable[2] = t;
  Recorder r = runProgram("T2 M6\nS1000 M4\nG43 H2 G0 Z10\nG4 P1.5\nG49 G0 Z20\nM30\n", o);
  ASSERT_EQ(r.toolChanges.size(), 1u);
  EXPECT_EQ(r.toolChanges[0], std::make_pair(1, 2));
  ASSERT_EQ(r.moves.size(), 2u);
  expectAt(r.moves[0], MoveKind::Rapid, 0, 0, 10);  // the tip position, offset not applied
  EXPECT_DOUBLE_EQ(r.moves[0].toolLengthOffset, 50);
  EXPECT_EQ(r.moves[0].tool, 2);
  EXPECT_DOUBLE_EQ(r.moves[0].spindle, -1000);
  EXPECT_DOUBLE_EQ(r.moves[1].toolLengthOffset, 0);
  ASSERT_EQ(r.dwells.size(), 1u);
  EXPECT_DOUBLE_EQ(r.dwells[0], 1.5);
}

TEST(Interpreter, ParametersReadThenAssign) {
  auto m = movesOf("#1=1\n#1=2 G0 X#1\nG0 X#1 Y[#1*2]\n#<_g>=3 #<loc>=4\nG0 X#<_g> Y#<loc>\nM2\n");
  ASSERT_EQ(m.size(), 3u);
  expectAt(m[0], MoveKind::Rapid, 1, 0, 0);  // the value before the line's assignment
  expectAt(m[1], MoveKind::Rapid, 2, 4, 0);
  expectAt(m[2], MoveKind::Rapid, 3, 4, 0);
}

TEST(Interpreter, OWordSubroutinesAndLoops) {
  auto sub = movesOf("o100 sub\nG1 X#1 Y#2\no100 endsub\nG0 X0 Y0\nF100\no100 call [3] [4]\n"
                     "o<later> call [7]\nM2\no<later> sub\nG0 X#1\no<later> endsub\n");
  ASSERT_EQ(sub.size(), 3u);
  expectAt(sub[1], MoveKind::Feed, 3, 4, 0);
  EXPECT_EQ(sub[1].line, 2);
  expectAt(sub[2], MoveKind::Rapid, 7, 4, 0);  // a sub defined after its call
  auto w = movesOf("#1=0\no1 while [#1 LT 3]\nG0 X#1\n#1=[#1+1]\no1 endwhile\nM2\n");
  ASSERT_EQ(w.size(), 3u);
  expectAt(w[2], MoveKind::Rapid, 2, 0, 0);
  auto i = movesOf("#1=2\no2 if [#1 GT 5]\nG0 X1\no2 elseif [#1 GT 1]\nG0 X2\no2 else\nG0 X3\n"
                   "o2 endif\nM2\n");
  ASSERT_EQ(i.size(), 1u);
  expectAt(i[0], MoveKind::Rapid, 2, 0, 0);
  auto e = movesOf("o2 if [0]\nG0 X1\no2 else\nG0 X3\no2 endif\nM2\n");
  ASSERT_EQ(e.size(), 1u);
  expectAt(e[0], MoveKind::Rapid, 3, 0, 0);
  auto rep = movesOf("o3 repeat [3]\nG91 G0 X1\no3 endrepeat\nM2\n");
  ASSERT_EQ(rep.size(), 3u);
  expectAt(rep[2], MoveKind::Rapid, 3, 0, 0);
  auto d = movesOf("#1=0\no4 do\nG0 X#1\n#1=[#1+1]\no4 while [#1 LT 2]\nM2\n");
  ASSERT_EQ(d.size(), 2u);
  auto b = movesOf("#1=0\no5 while [1]\n#1=[#1+1]\no6 if [#1 GT 2]\no5 break\no6 endif\n"
                   "o7 if [#1 EQ 1]\no5 continue\no7 endif\nG0 X#1\no5 endwhile\nM2\n");
  ASSERT_EQ(b.size(), 1u);
  expectAt(b[0], MoveKind::Rapid, 2, 0, 0);
  auto ret = movesOf("o<f> sub\no<f> return [#1*2]\no<f> endsub\no<f> call [5]\nG0 X#<_value>\nM2\n");
  ASSERT_EQ(ret.size(), 1u);
  expectAt(ret[0], MoveKind::Rapid, 10, 0, 0);
}

TEST(Interpreter, ErrorsNameLineAndColumn) {
  InputError g = errorOf("G1 X1 F100\nG12.5 X2\nM2\n");
  EXPECT_EQ(g.location().line, 2);
  EXPECT_EQ(g.location().col, 1);
  EXPECT_NE(std::string(g.what()).find("G12.5"), std::string::npos);
  InputError c = errorOf("G0 X0\nF10 G1 G2 X1\nM2\n");
  EXPECT_STREQ(c.what(), "G1 and G2 are both in modal group 1");
  EXPECT_EQ(c.location().line, 2);
  EXPECT_EQ(c.location().col, 8);
  EXPECT_EQ(c.location().str(), "t.ngc:2:8");
  InputError r = errorOf("G0 X0 Y0\nG2 X10 Y0 I3 J0 F100\nM2\n");  // r1 = 3, r2 = 7
  EXPECT_EQ(r.location().line, 2);
  EXPECT_NE(std::string(r.what()).find("radius"), std::string::npos);
  InputError f = errorOf("G0 X0\nG1 X1\nM2\n");
  EXPECT_EQ(f.location().line, 2);
  EXPECT_NE(std::string(f.what()).find("zero feed rate"), std::string::npos);
  EXPECT_NE(std::string(errorOf("G41 D1\n").what()).find("no diameter known for tool 1"),
            std::string::npos);
  EXPECT_NE(std::string(errorOf("G0 X1 X2\n").what()).find("multiple X"), std::string::npos);
  EXPECT_EQ(errorOf("G0 X1\nG2 X2 Y0 I1 K1 F10\n").location().line, 2);  // K in XY plane
}

TEST(Interpreter, DialectHabits) {
  // FreeCAD's K0 on XY arcs: accepted with one warning.
  auto k = runProgram("G0 X0 Y0\nG2 X10 Y0 I5 J0 K0.000 F100\nG2 X0 Y0 I-5 J0 K0\nM2\n");
  EXPECT_EQ(k.moves.size(), 3u);
  EXPECT_EQ(gWarnings.size(), 1u);
  // Unknown M code: a warning, not an error; no program end: a warning.
  auto u = runProgram("G0 X1\nM29\nG0 X2\n");
  EXPECT_EQ(u.moves.size(), 2u);
  ASSERT_EQ(gWarnings.size(), 2u);
  EXPECT_NE(gWarnings[0].message.find("M29"), std::string::npos);
  EXPECT_EQ(gWarnings[0].line, 2);
  // Fanuc: bare axis words after G80 use the motion mode before the cycle; LinuxCNC errors.
  const std::string g80 = "O1234\nG0 X0 Y0 Z5\nG98 G81 X1 Y1 Z-1 R1 F100\nG80\nZ10\nM30\n";
  InterpreterOptions fanuc;
  fanuc.dialect = Dialect::Fanuc;
  auto fm = movesOf(g80, fanuc);
  expectAt(fm.back(), MoveKind::Rapid, 1, 1, 10);
  EXPECT_EQ(fm.back().line, 5);
  InputError e = errorOf(g80);
  EXPECT_EQ(e.location().line, 5);
  // Vectric: words without spaces; CRLF; leading-dot numbers; block delete; comments.
  auto v = movesOf("G1X40.000A2.144Z20.048F3000.0\r\n/G0 X99\r\nG1 X.5 (note) Y-.25 ; end\r\nM2\r\n");
  ASSERT_EQ(v.size(), 2u);
  expectAt(v[0], MoveKind::Feed, 40, 0, 20.048, 2.144);
  expectAt(v[1], MoveKind::Feed, 0.5, -0.25, 20.048, 2.144);
  // Lines after M2 are not run; a %-wrapped program ends at the second %.
  EXPECT_EQ(movesOf("G0 X1\nM2\nG0 X2\n").size(), 1u);
  EXPECT_EQ(movesOf("%\nG0 X1\n%\nG0 X2\n").size(), 1u);
  // Path control and G40 are accepted.
  EXPECT_EQ(movesOf("G64 P0.01 Q0.01\nG61\nG61.1\nG40\nG0 X1\nM2\n").size(), 1u);
}

namespace {

// Generates "G1 X… Y… Z…" lines on the fly, so the test itself holds no program text.
class GeneratedProgram : public std::streambuf {
 public:
  explicit GeneratedProgram(int lines) : lines_(lines) {}

 protected:
  int_type underflow() override {
    if (i_ > lines_) return traits_type::eof();
    int n;
    if (i_ == 0) n = std::snprintf(buf_, sizeof buf_, "G21 G90 G1 F1000\n");
    else if (i_ == lines_) n = std::snprintf(buf_, sizeof buf_, "M2\n");
    else n = std::snprintf(buf_, sizeof buf_, "G1 X%.3f Y%.3f Z%.3f\n", (i_ % 1000) * 0.1,
                           (i_ % 777) * 0.1, -(i_ % 13) * 0.01);
    ++i_;
    setg(buf_, buf_, buf_ + n);
    return traits_type::to_int_type(buf_[0]);
  }

 private:
  int lines_;
  int i_ = 0;
  char buf_[96];
};

long residentKiB() {
  std::ifstream f("/proc/self/statm");
  long pages = 0, rss = 0;
  f >> pages >> rss;
  return rss * 4;
}

struct CountingSink : MoveSink {
  size_t n = 0;
  long rssAt10k = 0;
  void onMove(const Move&) override {
    if (++n == 10000) rssAt10k = residentKiB();
  }
};

}  // namespace

TEST(Interpreter, StreamingMemoryDoesNotGrow) {
  GeneratedProgram gen(200000);
  std::istream in(&gen);
  Interpreter interp;
  CountingSink sink;
  interp.run(in, "gen.ngc", sink);
  // 199999 G1 lines plus the zero-length move of "G1 F1000" (a motion G code without axis words
  // moves to where it is, as LinuxCNC emits it).
  EXPECT_EQ(sink.n, 200000u);
  EXPECT_EQ(interp.linesRead(), 200001u);
  const long growth = residentKiB() - sink.rssAt10k;
  EXPECT_LT(growth, 1024) << "resident memory grew by " << growth << " KiB";
}

TEST(MovesJsonl, WritesInterfaceFormatAndNothingOnError) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("voxcam_jsonl_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path good = dir / "a.ngc", out = dir / "a.jsonl";
  std::ofstream(good) << "T1 M6\nG0 X1 Y2 Z3\nG2 X3 Y2 I1 J0 F600\nM2\n";
  EXPECT_EQ(writeMovesJsonlFile(good.string(), out.string()), 2u);
  std::ifstream in(out);
  std::string l1, l2;
  std::getline(in, l1);
  std::getline(in, l2);
  EXPECT_EQ(l1, "{\"line\":2,\"kind\":\"rapid\",\"from\":[0,0,0,0],\"to\":[1,2,3,0],\"feed\":0,"
                "\"tool\":1}");
  EXPECT_EQ(l2, "{\"line\":3,\"kind\":\"arc\",\"from\":[1,2,3,0],\"to\":[3,2,3,0],\"feed\":600,"
                "\"tool\":1,\"center\":[2,2,3],\"plane\":\"xy\",\"dir\":\"cw\",\"turns\":0}");
  const fs::path bad = dir / "b.ngc", badOut = dir / "b.jsonl";
  std::ofstream(bad) << "G0 X1\nG1 X2\nM2\n";  // G1 without feed
  EXPECT_THROW(writeMovesJsonlFile(bad.string(), badOut.string()), InputError);
  EXPECT_FALSE(fs::exists(badOut));
  EXPECT_FALSE(fs::exists(badOut.string() + ".tmp"));
  fs::remove_all(dir);
}

// B (about Y) and C (about Z): absolute and incremental, work offsets (G10 L2, G92), G53, the
// parameters and a rotary-only move's feed in deg/min (LinuxCNC); `gcode moves` writes from_bc /
// to_bc on every move of a program that turns B or C, and not otherwise.
TEST(Interpreter, BAndCAxes) {
  InterpreterOptions o;
  o.onWarning = [](const Diagnostic&) {};
  const MoveList m = interpretString(
      "G21 G90 F100\nG0 X1 B10\nG1 C30\nG91 G1 B5 C-10\nG90\nG10 L2 P1 B100\nG0 B0\n"
      "G92 C0\nG0 C5\nG53 G0 C7\n#1=#5424\n#2=#<_C>\nG0 X#1 Y#2\nM2\n",
      o);
  ASSERT_EQ(m.size(), 7u);
  EXPECT_EQ(m[0].toBC, Vec2d(10, 0));
  EXPECT_EQ(m[1].fromBC, Vec2d(10, 0));
  EXPECT_EQ(m[1].toBC, Vec2d(10, 30));
  EXPECT_DOUBLE_EQ(m[1].feed, 100);  // deg/min: a rotary-only move
  EXPECT_EQ(m[2].toBC, Vec2d(15, 20));
  EXPECT_EQ(m[3].toBC, Vec2d(100, 20));  // B0 in a system whose B origin is 100
  // G92 C0 at C20: the program's C0 is machine 20; C5 is machine 25.
  EXPECT_EQ(m[4].toBC, Vec2d(100, 25));
  EXPECT_EQ(m[5].toBC, Vec2d(100, 7));  // G53: machine values
  // #5424 (B) and #<_C> are program values: B 0, C 7 - 20 = -13.
  EXPECT_NEAR(m[6].to[0], 0.0, 1e-12);
  EXPECT_NEAR(m[6].to[1], -13.0, 1e-12);
}

TEST(Interpreter, MovesJsonlCarriesBCOnlyWhenTheProgramTurnsThem) {
  const auto dir = std::filesystem::temp_directory_path() / "voxcam_bc_jsonl";
  std::filesystem::create_directories(dir);
  const auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir / name) << text;
    return (dir / name).string();
  };
  const auto read = [](const std::string& p) {
    std::ifstream f(p);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  };
  const std::string bc = write("bc.ngc", "G21 (C comment) F100\nG0 X1\nG1 C90\nM2\n");
  const std::string plain = write("plain.ngc", "G21 (Cut B side) F100\nG0 X1\nG1 X2 B0\nM2\n");
  writeMovesJsonlFile(bc, (dir / "bc.jsonl").string());
  writeMovesJsonlFile(plain, (dir / "plain.jsonl").string());
  const std::string a = read((dir / "bc.jsonl").string());
  EXPECT_NE(a.find("{\"line\":2,\"kind\":\"rapid\",\"from\":[0,0,0,0],\"to\":[1,0,0,0],"
                   "\"from_bc\":[0,0],\"to_bc\":[0,0]"),
            std::string::npos)
      << a;
  EXPECT_NE(a.find("\"from_bc\":[0,0],\"to_bc\":[0,90],\"feed\":100"), std::string::npos) << a;
  const std::string b = read((dir / "plain.jsonl").string());
  EXPECT_EQ(b.find("_bc"), std::string::npos) << b;  // B0 never turns B
  std::filesystem::remove_all(dir);
}
