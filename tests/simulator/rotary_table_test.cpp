// The C rotary table folded into workpiece-frame motion (simulator/rotary_table.h): a C turn at
// a known radius traces that circle within the tolerance, a fixed C rotates the move, two rotary
// axes are refused with the lines, and a groove cut by turning C lies where it should.
#include <gtest/gtest.h>

#include <cmath>

#include "core/cutter.h"
#include "core/errors.h"
#include "gcode/interpreter.h"
#include "simulator/rotary_table.h"
#include "simulator/simulation.h"
#include "simulator/stock.h"

using namespace voxcam;
using namespace voxcam::simulator;

namespace {

gcode::MoveList program(const std::string& text) {
  gcode::InterpreterOptions o;
  o.onWarning = [](const gcode::Diagnostic&) {};
  return gcode::interpretString(text, o);
}

}  // namespace

TEST(RotaryTable, CTurnTracesTheCircleWithinTolerance) {
  const gcode::MoveList m = program("G21 F100\nG1 X10 Y0 Z-1\nG1 C90\nM2\n");
  ASSERT_EQ(programRotaryAxis(m), RotaryAxis::C);
  const double tol = 0.005, reach = 10;
  const gcode::MoveList f = foldRotaryTable(m, reach, tol);
  ASSERT_GT(f.size(), 10u);
  EXPECT_EQ(f[0].to, m[0].to);  // no C: copied
  double worst = 0;
  for (size_t i = 1; i < f.size(); ++i) {
    EXPECT_EQ(f[i].line, 3);
    EXPECT_NEAR(f[i].to.head<2>().norm(), 10.0, 1e-12);  // every piece ends on the circle
    const Vec2d mid = 0.5 * (f[i].from.head<2>() + f[i].to.head<2>());
    worst = std::max(worst, 10.0 - mid.norm());  // the chord's sagitta
    EXPECT_EQ(f[i].toBC, Vec2d::Zero());
    EXPECT_EQ(f[i].from, f[i - 1].to);
  }
  EXPECT_LE(worst, tol);
  EXPECT_GT(worst, 0.25 * tol);  // not needlessly fine
  // C counter-clockwise seen from +Z: X10 at C90 is Y10 on the workpiece.
  EXPECT_NEAR(f.back().to[0], 0.0, 1e-12);
  EXPECT_NEAR(f.back().to[1], 10.0, 1e-12);
  EXPECT_NEAR(f.back().to[2], -1.0, 1e-12);
}

TEST(RotaryTable, FixedCRotatesTheMoveAndRefusalsNameTheLine) {
  const gcode::MoveList m = program("G21 F100\nG0 C90\nG1 X10 Y0 Z-1\nM2\n");
  const gcode::MoveList f = foldRotaryTable(m, 10, 0.005);
  const gcode::Move& last = f.back();
  EXPECT_EQ(last.line, 3);
  EXPECT_NEAR(last.to[0], 0.0, 1e-12);
  EXPECT_NEAR(last.to[1], 10.0, 1e-12);
  EXPECT_EQ(programRotaryAxis(program("G21 F100\nG0 X1\nG1 B10\nM2\n")), RotaryAxis::B);
  try {
    programRotaryAxis(program("G21 F100\nG0 X1\nG1 B10\nG1 A5\nM2\n"));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("A (line 4) and B (line 3)"), std::string::npos)
        << e.what();
  }
  try {
    programRotaryAxis(program("G21 F100\nG0 A10\nG1 X1\nG1 C5\nM2\n"));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("A (line 2) and C (line 4)"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(programRotaryAxis(program("G21 F100\nG0 A10\nM2\n")), RotaryAxis::A);
  EXPECT_EQ(programRotaryAxis(program("G21 F100\nG0 X1 C0 B0\nM2\n")), RotaryAxis::None);
}

TEST(RotaryTable, GrooveCutByTurningTheTable) {
  // A 2 mm flat end mill at X10, 1 mm deep, while the table turns 180°: a half-ring groove of
  // radii 9..11 on the +Y half (C counter-clockwise), nothing on the -Y half.
  const double v = 0.1;
  Stock s = Stock::box(Aabb{Vec3d(-15, -15, -3), Vec3d(15, 15, 0)}, v);
  const gcode::MoveList m =
      program("G21 F300\nG0 X10 Y0 Z2\nG1 Z-1\nG1 C180\nG0 Z2\nM2\n");
  const gcode::MoveList f = foldRotaryTable(m, maxRadiusAboutZ(m) + 1, 0.05 * v);
  SimulationOptions o;
  o.backend = Backend::Cpu;
  Simulation sim(s, {{0, Cutter::flat(2)}}, o);
  sim.run(f);
  sim.finish();
  for (double deg : {20.0, 90.0, 160.0}) {
    const double a = degToRad(deg);
    EXPECT_FALSE(s.inside(Vec3d(10 * std::cos(a), 10 * std::sin(a), -0.5))) << deg;
    EXPECT_TRUE(s.inside(Vec3d(12 * std::cos(a), 12 * std::sin(a), -0.5))) << deg;
    EXPECT_TRUE(s.inside(Vec3d(8 * std::cos(a), 8 * std::sin(a), -0.5))) << deg;
    EXPECT_TRUE(s.inside(Vec3d(10 * std::cos(a), -10 * std::sin(a), -0.5))) << deg;
  }
}
