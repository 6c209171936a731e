// Header tool comments as real posts write them (strings from the shared corpus files).
#include "gcode/tool_header.h"

#include <gtest/gtest.h>

#include <sstream>

#include "gcode/interpreter.h"

using namespace voxcam::gcode;

TEST(ToolHeader, FusionFlatBallDrill) {
  ToolDef t;
  ASSERT_TRUE(parseToolComment("T1 D=0.1875 CR=0. - ZMIN=-0.8268 - FLAT END MILL", t));
  EXPECT_EQ(t.number, 1);
  EXPECT_DOUBLE_EQ(t.diameter, 0.1875);
  EXPECT_DOUBLE_EQ(t.cornerRadius, 0);
  ASSERT_TRUE(parseToolComment("T1 D=0.5 CR=0.25 - ZMIN=-0.6275 - BALL END MILL", t));
  EXPECT_DOUBLE_EQ(t.cornerRadius, 0.25);
  EXPECT_EQ(t.spec(), "ball:0.5");
  ASSERT_TRUE(parseToolComment("T1  D=1. CR=0. TAPER=118DEG - ZMIN=-1. - DRILL", t));
  EXPECT_DOUBLE_EQ(t.taperAngleDeg, 118);
  EXPECT_EQ(t.spec(), "vee:1:118");
  ASSERT_TRUE(parseToolComment("T2  D=6. CR=0. - flat end mill", t));
  EXPECT_EQ(t.number, 2);
  EXPECT_EQ(t.spec(), "flat:6");
  ASSERT_TRUE(parseToolComment("T3 D=10 CR=1 - BULL NOSE END MILL", t));
  EXPECT_EQ(t.spec(), "bull:10:1");
}

TEST(ToolHeader, OtherPosts) {
  ToolDef t;
  ASSERT_TRUE(parseToolComment(" T0 : 1.0 ", t));  // CamBam
  EXPECT_EQ(t.number, 0);
  EXPECT_DOUBLE_EQ(t.diameter, 1.0);
  ASSERT_TRUE(parseToolComment(" T1 ENDMILL ROUGH , DIAMETER = 0.25 , LENGTH = 3.", t));  // MAXNC
  EXPECT_DOUBLE_EQ(t.diameter, 0.25);
  ASSERT_TRUE(parseToolComment("T4 D=3.175 ballend", t));  // FreeCAD-style
  EXPECT_EQ(t.spec(), "ball:3.175");
  EXPECT_FALSE(parseToolComment("Tool: 1/4 in Carbide End Mill", t));
  EXPECT_FALSE(parseToolComment("T1 M6", t));
  EXPECT_FALSE(parseToolComment("3MM CRB 2FL 12 LOC", t));
  // A tool number past any table is no header (fuzz_gcode found it overflowing an int).
  EXPECT_FALSE(parseToolComment("T188888888888888888888 D=6 - FLAT END MILL", t));
  EXPECT_FALSE(parseToolComment("T1000000 D=6", t));
  ASSERT_TRUE(parseToolComment("T999999 D=6 - FLAT END MILL", t));
  EXPECT_EQ(t.number, 999999);
}

TEST(ToolHeader, InchProgramConvertsToMm) {
  InterpreterOptions o;
  o.onWarning = [](const Diagnostic&) {};
  Interpreter interp(o);
  MoveCollector c;
  std::istringstream in(
      "%\n(T1 D=0.5 CR=0.25 - ZMIN=-0.6275 - BALL END MILL)\nN10 G90 G94 G17 G91.1\nN15 G20\n"
      "T1 M6\nG0 X1\nM30\n%\n");
  interp.run(in, "h.ngc", c);
  ASSERT_EQ(interp.headerTools().count(1), 1u);
  const ToolDef& t = interp.headerTools().at(1);
  EXPECT_DOUBLE_EQ(t.diameter, 12.7);
  EXPECT_EQ(t.spec(), "ball:12.7");
  ASSERT_EQ(c.moves.size(), 1u);
  EXPECT_DOUBLE_EQ(c.moves[0].to[0], 25.4);
  EXPECT_EQ(c.moves[0].tool, 1);
}
