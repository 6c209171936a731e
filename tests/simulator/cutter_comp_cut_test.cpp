// A program posted with cutter compensation (G41 D1, "in control"), cut on a voxel blank: the
// walls lie on the programmed outline, not a tool radius inside it, within the voxel's
// uncertainty. The interpreter's compensated path (gcode/cutter_comp.h) is what the simulator
// cuts.
#include <gtest/gtest.h>

#include "core/cutter.h"
#include "gcode/interpreter.h"
#include "simulator/simulation.h"
#include "simulator/stock.h"

using namespace voxcam;
using namespace voxcam::simulator;

namespace {

// Where the byte field crosses the surface level between a (air) and b (material).
Vec3d wallBetween(const Stock& s, Vec3d a, Vec3d b) {
  for (int i = 0; i < 60; ++i) {
    const Vec3d m = 0.5 * (a + b);
    (s.sample(m) > 128.0f ? b : a) = m;
  }
  return 0.5 * (a + b);
}

}  // namespace

TEST(CutterCompCut, G41OutlineLeavesTheWallsOnTheProgrammedSquare) {
  const double v = 0.1;
  Stock s = Stock::box(Aabb{Vec3d(0, 0, -4), Vec3d(40, 40, 0)}, v);
  gcode::InterpreterOptions io;
  io.onWarning = [](const gcode::Diagnostic&) {};
  io.cutterDiameters[1] = 6.0;  // as the CLI's --tool T1=flat:6
  // The part is the square (10,10)-(30,30); its outline is programmed, clockwise, with G41:
  // the controller keeps the 6 mm cutter outside it.
  const gcode::MoveList moves = gcode::interpretString(
      "G21 G17 G90 F600\n"
      "T1 M6\n"
      "G0 X0 Y-5 Z5\n"
      "G0 Z-2\n"
      "G41 D1\n"
      "G1 X10 Y10\n"
      "G1 Y30\n"
      "G1 X30\n"
      "G1 Y10\n"
      "G1 X10\n"
      "G40\n"
      "G0 X0 Y-5\n"
      "G0 Z5\n"
      "M2\n",
      io);
  SimulationOptions o;
  o.backend = Backend::Cpu;
  Simulation sim(s, {{1, Cutter::flat(6)}}, o);
  sim.run(moves);
  sim.finish();
  // Half a voxel: the trilinear surface of the byte ramp is exact to a fraction of a voxel for
  // a flat wall (removal_impl.h); an uncompensated cut would put the walls 3 mm inside.
  const double tol = 0.5 * v;
  const double z = -1.0;
  EXPECT_NEAR(wallBetween(s, Vec3d(8, 20, z), Vec3d(12, 20, z)).x(), 10.0, tol);   // left
  EXPECT_NEAR(wallBetween(s, Vec3d(32, 20, z), Vec3d(28, 20, z)).x(), 30.0, tol);  // right
  EXPECT_NEAR(wallBetween(s, Vec3d(20, 32, z), Vec3d(20, 28, z)).y(), 30.0, tol); // top
  EXPECT_NEAR(wallBetween(s, Vec3d(20, 8, z), Vec3d(20, 12, z)).y(), 10.0, tol);  // bottom
  // The outside corners are rounded by the tool radius about the corner: material survives on
  // the corner itself, and the cut reaches 3 mm diagonally from it.
  EXPECT_TRUE(s.inside(Vec3d(29.9, 29.9, z)));
  EXPECT_FALSE(s.inside(Vec3d(30 + 2.0, 30 + 2.0, z)));
  // Below the cutting depth nothing was removed.
  EXPECT_TRUE(s.inside(Vec3d(8, 20, -3)));
}
