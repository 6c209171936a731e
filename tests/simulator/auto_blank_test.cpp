// simulator/auto_blank.h: `--blank auto` (issue 23, item 5) on programs with known extents.
#include "simulator/auto_blank.h"

#include <gtest/gtest.h>

#include "core/blank_spec.h"
#include "core/errors.h"
#include "gcode/interpreter.h"

using namespace voxcam;
using namespace voxcam::simulator;

namespace {

Aabb boxOf(const AutoBlank& a) { return BlankSpec::parse(a.spec).box; }

}  // namespace

TEST(AutoBlank, CuttingExtentsPlusToolRadiusAndMargin) {
  // Rapid down to Z0 (the stock top a post approaches), plunge to Z-2, a slot X5..X40 at Y10,
  // and a rapid far away that must not widen the box.
  const gcode::MoveList moves = gcode::interpretString(
      "G21 G90\nG0 Z5\nG0 X5 Y10\nG0 Z0\nG1 Z-2 F200\nG1 X40\nG0 Z5\nG0 X300 Y300\nM2\n");
  const std::map<int, Cutter> tools = {{-1, Cutter::flat(6)}};
  const AutoBlank a = resolveAutoBlank("auto", moves, tools, std::nullopt, "p.ngc");
  EXPECT_EQ(a.source, "toolpath");
  EXPECT_EQ(a.entryLine, 5);
  const Aabb b = boxOf(a);
  EXPECT_DOUBLE_EQ(b.min.x(), 5 - 3 - 1);
  EXPECT_DOUBLE_EQ(b.max.x(), 40 + 3 + 1);
  EXPECT_DOUBLE_EQ(b.min.y(), 10 - 3 - 1);
  EXPECT_DOUBLE_EQ(b.max.y(), 10 + 3 + 1);
  EXPECT_DOUBLE_EQ(b.min.z(), -2 - 1);
  EXPECT_DOUBLE_EQ(b.max.z(), 0);
  // Margin 0.5.
  const Aabb b2 = boxOf(resolveAutoBlank("auto:0.5", moves, tools, std::nullopt, "p.ngc"));
  EXPECT_DOUBLE_EQ(b2.max.x(), 40 + 3 + 0.5);
  EXPECT_DOUBLE_EQ(b2.min.z(), -2.5);
}

TEST(AutoBlank, ArcsWidenTheBoxBeyondTheirEnds) {
  // A full circle of radius 10 about (0, 0) from (10, 0): the box reaches ±10 in X and Y.
  const gcode::MoveList moves =
      gcode::interpretString("G21 G90\nG0 X10 Y0 Z1\nG1 Z-1 F100\nG3 X10 Y0 I-10 J0\nM2\n");
  const std::map<int, Cutter> tools = {{-1, Cutter::ball(2)}};
  const Aabb b = boxOf(resolveAutoBlank("auto:0", moves, tools, std::nullopt, "c.ngc"));
  EXPECT_NEAR(b.min.x(), -11, 1e-3);
  EXPECT_NEAR(b.max.y(), 11, 1e-3);
  EXPECT_NEAR(b.min.y(), -11, 1e-3);
  EXPECT_DOUBLE_EQ(b.max.z(), 1);
}

TEST(AutoBlank, TheHeaderStockWins) {
  const gcode::MoveList moves = gcode::interpretString("G0 Z1\nG1 Z-1 F100\nG1 X5\nM2\n");
  Aabb header;
  header.min = Vec3d(0, 0, -19.05);
  header.max = Vec3d(177.8, 177.8, 0);
  const AutoBlank a = resolveAutoBlank("auto", moves, {{-1, Cutter::flat(3)}}, header, "p");
  EXPECT_EQ(a.source, "header");
  EXPECT_DOUBLE_EQ(boxOf(a).max.x(), 177.8);
}

TEST(AutoBlank, RefusesWhatItCannotGuess) {
  const std::map<int, Cutter> tools = {{-1, Cutter::flat(3)}};
  EXPECT_THROW(
      resolveAutoBlank("auto", gcode::interpretString("G0 X1 Z5\nM2\n"), tools, std::nullopt, "p"),
      InputError);  // no cutting move
  EXPECT_THROW(resolveAutoBlank("auto", gcode::interpretString("G0 Z5\nG1 X1 A90 F100\nM2\n"),
                                tools, std::nullopt, "p"),
               InputError);  // rotary: a cyl: blank is needed
  EXPECT_THROW(autoBlankMargin("auto:-1"), InputError);
  EXPECT_THROW(autoBlankMargin("auto:x"), InputError);
  EXPECT_TRUE(isAutoBlank("auto"));
  EXPECT_TRUE(isAutoBlank("auto:2"));
  EXPECT_FALSE(isAutoBlank("autobox.stl"));
}
