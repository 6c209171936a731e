// Cutter radius compensation (gcode/cutter_comp.h) against exact geometry: a square cut with
// G41 (outside: the walls one radius out, the corners rounded by arcs of the radius about the
// programmed corners) and G42 (inside: the corners trimmed to the offset lines' intersections),
// a circle pocket, an entry ramp, the XZ plane, G41.1 with its own diameter, and LinuxCNC's
// refusals naming the line. LinuxCNC's own demo programs are compared move by move in
// lcnc_oracle_test.
#include <gtest/gtest.h>

#include <sstream>
#include <string>

#include "core/errors.h"
#include "gcode/interpreter.h"

using namespace voxcam;
using namespace voxcam::gcode;

namespace {

InterpreterOptions withTool(double diameter) {
  InterpreterOptions o;
  o.onWarning = [](const Diagnostic&) {};
  ToolDef t;
  t.number = 1;
  t.diameter = diameter;
  o.toolTable[1] = t;
  return o;
}

InputError errorOf(const std::string& program, const InterpreterOptions& o) {
  try {
    interpretString(program, o);
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "no error for:\n" << program;
  return InputError("none", SourceLocation{});
}

void expectAt(const Vec4d& p, double x, double y, double z, const char* what) {
  EXPECT_NEAR(p[0], x, 1e-9) << what;
  EXPECT_NEAR(p[1], y, 1e-9) << what;
  EXPECT_NEAR(p[2], z, 1e-9) << what;
}

// The square (0,0)-(20,20) traversed clockwise from (0,0): up, right, down, left.
const char* kSquare =
    "G21 G17 G90 F300\n"       // 1
    "G0 X-10 Y-5 Z1\n"         // 2
    "G1 Z-1\n"                 // 3
    "%s D1\n"                  // 4
    "G1 X0 Y0\n"               // 5  entry
    "G1 Y20\n"                 // 6
    "G1 X20\n"                 // 7
    "G1 Y0\n"                  // 8
    "G1 X0\n"                  // 9
    "G40\n"                    // 10
    "G0 X-10 Y-10\n"           // 11
    "M2\n";

std::string square(const char* comp) {
  char buf[512];
  std::snprintf(buf, sizeof buf, kSquare, comp);
  return buf;
}

}  // namespace

TEST(CutterComp, G41OutsideSquareIsOffsetByTheRadiusWithArcsAtTheCorners) {
  const MoveList m = interpretString(square("G41"), withTool(6));
  // rapid, Z feed, entry, side, arc, side, arc, side, arc, side, exit
  ASSERT_EQ(m.size(), 11u);
  // The entry (line 5) turns left into line 6: an inside corner, so it ends on the offset of
  // line 6 (x = -3) where the entry's own offset line meets it.
  EXPECT_EQ(m[2].line, 5);
  EXPECT_NEAR(m[2].to[0], -3.0, 1e-9);
  const struct {
    int line;
    MoveKind kind;
    double x, y;
    double cx, cy;  // arcs: centre
  } want[] = {
      {6, MoveKind::Feed, -3, 20, 0, 0},  {7, MoveKind::Arc, 0, 23, 0, 20},
      {7, MoveKind::Feed, 20, 23, 0, 0},  {8, MoveKind::Arc, 23, 20, 20, 20},
      {8, MoveKind::Feed, 23, 0, 0, 0},   {9, MoveKind::Arc, 20, -3, 20, 0},
      {9, MoveKind::Feed, 0, -3, 0, 0},
  };
  for (size_t i = 0; i < std::size(want); ++i) {
    const Move& mv = m[3 + i];
    SCOPED_TRACE("move " + std::to_string(3 + i));
    EXPECT_EQ(mv.line, want[i].line);
    EXPECT_EQ(mv.kind, want[i].kind);
    expectAt(mv.to, want[i].x, want[i].y, -1, "end");
    EXPECT_EQ(mv.from, m[2 + i].to);  // the path is continuous
    if (mv.kind == MoveKind::Arc) {
      EXPECT_TRUE(mv.cw);  // around the corner, clockwise like the square
      EXPECT_NEAR(mv.center[0], want[i].cx, 1e-9);
      EXPECT_NEAR(mv.center[1], want[i].cy, 1e-9);
      EXPECT_NEAR((mv.from.head<2>() - mv.center.head<2>()).norm(), 3.0, 1e-9);
    }
  }
  // G40: the exit move starts where the tool is and goes to the programmed point.
  EXPECT_EQ(m[10].line, 11);
  expectAt(m[10].from, 0, -3, -1, "exit start");
  expectAt(m[10].to, -10, -10, -1, "exit end");
}

TEST(CutterComp, G42InsideSquareTrimsTheCorners) {
  const MoveList m = interpretString(square("G42"), withTool(6));
  // rapid, Z feed, entry, the entry's corner (outside: the path turns left, the tool is on the
  // right), 4 sides (no arcs at the inside corners), exit
  ASSERT_EQ(m.size(), 9u);
  EXPECT_EQ(m[3].kind, MoveKind::Arc);
  EXPECT_EQ(m[3].line, 6);
  expectAt(m[3].to, 3, 0, -1, "corner arc to the offset of line 6");
  expectAt(m[4].to, 3, 17, -1, "up");
  expectAt(m[5].to, 17, 17, -1, "right");
  expectAt(m[6].to, 17, 3, -1, "down");
  expectAt(m[7].to, 0, 3, -1, "left (G40: ends at its compensated end)");
  for (int i = 4; i <= 7; ++i) {
    EXPECT_EQ(m[size_t(i)].kind, MoveKind::Feed);
    EXPECT_EQ(m[size_t(i)].line, i + 2);
  }
}

TEST(CutterComp, CirclePocketArcIsTheProgrammedCircleLessTheRadius) {
  // G41 on a counter-clockwise circle keeps the tool inside: radius 10 - 3.
  const MoveList m = interpretString(
      "G21 G90 F200\nG0 X0 Y0 Z0\nG41 D1\nG1 X10 Y0\nG3 X10 Y0 I-10 J0\nG40\nG1 X0 Y0\nM2\n",
      withTool(6));
  const Move* full = nullptr;
  for (const Move& mv : m)
    if (mv.kind == MoveKind::Arc && mv.line == 5) full = &mv;
  ASSERT_NE(full, nullptr);
  EXPECT_FALSE(full->cw);
  EXPECT_NEAR(full->center[0], 0, 1e-9);
  EXPECT_NEAR(full->center[1], 0, 1e-9);
  EXPECT_NEAR((full->to.head<2>() - full->center.head<2>()).norm(), 7.0, 1e-9);
  expectAt(full->to, 7, 0, 0, "end of the circle");
}

TEST(CutterComp, EntryRampEndsAtDepthOneRadiusToTheSide) {
  // Entry with Z: the move goes down while it moves onto the offset; direction +X, G41 left
  // is +Y.
  const MoveList m = interpretString(
      "G21 G90 F200\nG0 X-10 Y0 Z2\nG41 D1 G1 X0 Z-2\nG1 X30\nG40\nG0 Z5\nM2\n", withTool(8));
  ASSERT_GE(m.size(), 3u);
  EXPECT_EQ(m[1].line, 3);
  expectAt(m[1].to, 0, 4, -2, "entry");
  expectAt(m[2].to, 30, 4, -2, "cut");
  // After G40 a Z-only move goes to the programmed XY point (LinuxCNC).
  expectAt(m[3].to, 30, 0, 5, "retract");
}

TEST(CutterComp, G41_1TakesItsDiameterFromTheDWord) {
  // "G41.1 D1": a 1 mm diameter, not tool 1 (no tool table needed).
  InterpreterOptions o;
  o.onWarning = [](const Diagnostic&) {};
  const MoveList b = interpretString(square("G41.1"), o);
  ASSERT_EQ(b.size(), 11u);
  expectAt(b[3].to, -0.5, 20, -1, "D is the diameter");
}

TEST(CutterComp, XZPlaneOffsetsInXAndZ) {
  // G18: the plane's first axis is Z, its second X (LinuxCNC). Moving +Z with G41 the tool is
  // on the left seen from +Y, i.e. at +X... the offset is along X by the radius.
  const MoveList m = interpretString(
      "G21 G18 G90 F200\nG0 X0 Y0 Z-10\nG41 D1\nG1 X5 Z0\nG1 Z20\nG40\nG0 X30\nM2\n",
      withTool(4));
  // Line 5: programmed along +Z at X = 5; compensated at X = 5 ± 2, Y untouched.
  const Move* side = nullptr;
  for (const Move& mv : m)
    if (mv.line == 5 && mv.kind == MoveKind::Feed) side = &mv;
  ASSERT_NE(side, nullptr);
  EXPECT_NEAR(std::abs(side->to[0] - 5.0), 2.0, 1e-9);
  EXPECT_NEAR(side->to[1], 0.0, 1e-12);
  EXPECT_NEAR(side->to[2], 20.0, 1e-9);
  EXPECT_NEAR(side->from[0], side->to[0], 1e-9);  // parallel to the programmed line
}

TEST(CutterComp, RefusalsNameTheLine) {
  const InterpreterOptions o = withTool(6);
  const auto check = [&](const std::string& prog, int line, const std::string& text) {
    const InputError e = errorOf(prog, o);
    EXPECT_EQ(e.location().line, line) << e.what();
    EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
  };
  // Entry shorter than the radius.
  check("G21 F100\nG0 X0 Y0\nG41 D1\nG1 X2\nM2\n", 4, "entry move is not greater than the tool radius");
  // A 2 mm notch for a 6 mm tool: the trimmed move would run backwards.
  check("G21 F100\nG0 X-10 Y0\nG42 D1\nG1 X0 Y0\nG1 Y20\nG1 X2\nG1 Y0\nG1 X10\nG40\nM2\n", 7,
        "cannot be reached by the tool without gouging");
  // An inside arc smaller than the tool.
  check("G21 F100\nG0 X-10 Y0\nG41 D1\nG1 X0 Y0\nG3 X4 Y0 R2\nG40\nM2\n", 5,
        "tool radius not less than arc radius");
  check("G21 F100\nG41 D1\nG42 D1\nM2\n", 3, "cannot turn cutter radius compensation on when it is on");
  check("G21 F100\nG0 X-10\nG41 D1\nG1 X0\nG28\nM2\n", 5, "G28 or G30");
  check("G21 F100\nG41 D1\nG81 X0 Y0 Z-1 R1\nM2\n", 3, "canned cycles");
  check("G21 F100\nG41 D1\nG18\nM2\n", 3, "cannot change planes");
  check("G21 F100\nG19\nG41 D1\nM2\n", 3, "only in the XY and XZ planes");
  check("G21 F100\nG0 X-10\nG41 D1\nG1 X0\nG1 Y10\nG40\nG2 X10 Y0 R10\nM2\n", 7,
        "must be straight");
  check("G21 F100\nG1 X1 D1\nM2\n", 2, "D word with no G41 or G42");
  check("G21 F100\nG41.1\nM2\n", 2, "G41.1 with no D word");
  check("G21 F100\nG41 D2\nM2\n", 2, "no diameter known for tool 2");
}

TEST(CutterComp, ToolDiameterFromHeaderCommentOrFallback) {
  // A Fusion-style header comment describes T3; G41 without D uses the loaded tool.
  InterpreterOptions o;
  o.onWarning = [](const Diagnostic&) {};
  const MoveList m = interpretString(
      "(T3 D=10. CR=0. - ZMIN=-5. - flat end mill)\nG21 F100\nT3 M6\nG0 X-20 Y0\nG41\nG1 X0\n"
      "G1 X30\nG40\nM2\n",
      o);
  ASSERT_GE(m.size(), 3u);
  EXPECT_NEAR(m[2].to[1], 5.0, 1e-9);
  // Tool 4 is described nowhere: the fallback (--tool) diameter is used.
  o.compDiameter = 2;
  const MoveList f = interpretString("G21 F100\nT4 M6\nG0 X-20 Y0\nG42\nG1 X0\nG1 X30\nG40\nM2\n", o);
  ASSERT_GE(f.size(), 3u);
  EXPECT_NEAR(f[2].to[1], -1.0, 1e-9);
}

TEST(CutterComp, DwellWaitsBehindTheQueuedMove) {
  struct Events : MoveSink {
    std::string order;
    // (appends, not "m" + to_string: GCC 12's -Wrestrict misfires on that)
    void onMove(const Move& m) override { order.append("m").append(std::to_string(m.line)).append(" "); }
    void onDwell(int line, double) override { order.append("d").append(std::to_string(line)).append(" "); }
  } ev;
  Interpreter in(withTool(6));
  std::istringstream prog("G21 F100\nG0 X-10 Y0\nG41 D1\nG1 X0\nG4 P1\nG1 X10\nG40\nM2\n");
  in.run(prog, "<dwell>", ev);
  // The entry (line 4) is released only when line 6 is known; the dwell stays behind it.
  EXPECT_EQ(ev.order, "m2 m4 d5 m6 ");
}
