// Machine profiles (gcode/machine_profile.h): parsing and its errors, travel limits on every move
// (arcs by their extent, the work offset), and exact cycle times from the profile: a trapezoid
// feed, per-axis rapids, tool-change time and the time per operation heading.
#include <gtest/gtest.h>

#include <sstream>

#include "core/errors.h"
#include "gcode/cycle_time.h"
#include "gcode/interpreter.h"
#include "gcode/machine_profile.h"

using namespace voxcam;
using namespace voxcam::gcode;

namespace {

MoveList program(const std::string& text) {
  InterpreterOptions o;
  o.onWarning = [](const Diagnostic&) {};
  return interpretString(text, o);
}

std::string errorOf(const std::string& json) {
  try {
    parseMachineProfile(json, "m.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

// The estimator as the simulation job runs it: streaming, with tool changes and headings.
CycleTime timeOf(const std::string& text, const MachineLimits& lim) {
  InterpreterOptions o;
  o.onWarning = [](const Diagnostic&) {};
  Interpreter in(o);
  CycleTimeEstimator e(lim);
  std::istringstream s(text);
  in.run(s, "<t>", e);
  return e.finish();
}

}  // namespace

TEST(MachineProfile, ParsesEveryKey) {
  const MachineProfile p = parseMachineProfile(
      R"({"name": "VMC", "rapid_mm_min": 24000, "axis_rapid": {"x": 20000, "z": 10000, "a": 3600},
          "max_feed_mm_min": 8000, "accel_mm_s2": 1500, "junction_deviation_mm": 0.02,
          "tool_change_s": 7, "rapid": "dogleg", "travel": {"x": [-400, 400], "c": [0, 360]},
          "work_offset": [10, 20, -300]})",
      "m.json");
  EXPECT_EQ(p.name, "VMC");
  EXPECT_EQ(p.limits.rapidRate, 24000);
  EXPECT_EQ(p.limits.axisRapid, Vec3d(20000, 0, 10000));
  EXPECT_EQ(p.limits.rotaryRapidDegPerMin, 3600);
  EXPECT_EQ(p.limits.maxFeed, 8000);
  EXPECT_EQ(p.limits.accel, 1500);
  EXPECT_EQ(p.limits.junctionDeviation, 0.02);
  EXPECT_EQ(p.limits.toolChangeSeconds, 7);
  EXPECT_TRUE(p.rapidDogleg);
  ASSERT_TRUE(p.travel[0].has_value());
  EXPECT_EQ(p.travel[0]->second, 400);
  EXPECT_FALSE(p.travel[1].has_value());
  EXPECT_EQ(p.travel[5]->second, 360);
  EXPECT_EQ(p.workOffset, Vec3d(10, 20, -300));
}

TEST(MachineProfile, ErrorsNameTheKey) {
  EXPECT_NE(errorOf(R"({"travel": {"x": [5, -5]}})").find("travel.x: min must be below max"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"travel": {"q": [0, 1]}})").find("travel.q: unknown axis"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"rapid_mm_min": -1})").find("rapid_mm_min: must be > 0"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"rapid": "curvy"})").find("rapid: expected"), std::string::npos);
  EXPECT_NE(errorOf(R"({"spindle_rpm": 1})").find("spindle_rpm: unknown key"), std::string::npos);
  EXPECT_NE(errorOf("{").find("not valid JSON"), std::string::npos);
  EXPECT_NE(errorOf("{}").find("no error"), std::string::npos);
  EXPECT_THROW(readMachineProfile("/nonexistent/m.json"), InputError);
}

TEST(MachineProfile, TravelLimitsOnEveryMove) {
  const MachineProfile p =
      parseMachineProfile(R"({"travel": {"x": [-100, 100], "z": [-50, 10]}})", "m.json");
  // Line 3 goes past X+100 and line 4 comes back from there; line 5's arc ends inside but bulges
  // to X105; line 6 dives under Z-50 and line 7 stays there.
  const MoveList m = program(
      "G21 G90 F100\nG0 X0 Y0 Z5\nG1 X120\nG0 X90 Y0\nG2 X90 Y-30 I0 J-15\nG1 Z-60\nG1 X0\nM2\n");
  size_t total = 0;
  const auto ev = checkTravel(m, p, 4, &total);
  ASSERT_EQ(ev.size(), 4u);  // at most 4 kept
  EXPECT_EQ(total, 5u);
  EXPECT_EQ(ev[0].line, 3);
  EXPECT_EQ(ev[0].axis, 'X');
  EXPECT_DOUBLE_EQ(ev[0].value, 120);
  EXPECT_DOUBLE_EQ(ev[0].limit, 100);
  EXPECT_EQ(ev[1].line, 4);
  EXPECT_EQ(ev[2].line, 5);
  EXPECT_NEAR(ev[2].value, 105, 1e-3);  // centre X90, radius 15
  EXPECT_EQ(ev[3].line, 6);
  EXPECT_EQ(ev[3].axis, 'Z');
  EXPECT_DOUBLE_EQ(ev[3].value, -60);
  EXPECT_DOUBLE_EQ(ev[3].limit, -50);
  // The work offset moves the program inside the limits: X0 of the program is machine X-50.
  const MachineProfile q = parseMachineProfile(
      R"({"travel": {"x": [-100, 100]}, "work_offset": [-50, 0, 0]})", "m.json");
  EXPECT_EQ(checkTravel(program("G21 F100\nG1 X120\nM2\n"), q, 10).size(), 0u);
  EXPECT_EQ(checkTravel(program("G21 F100\nG1 X-60\nM2\n"), q, 10).size(), 1u);
}

TEST(MachineProfile, ExactCycleTimes) {
  MachineLimits lim;
  lim.accel = 100;  // mm/s²
  // One 200 mm feed at 100 mm/s from rest to rest: 1 s up (50 mm), 1 s cruise (100 mm), 1 s
  // down (50 mm).
  EXPECT_NEAR(timeOf("G21 G90 G1 X200 F6000\nM2\n", lim).total_s, 3.0, 1e-9);
  // A triangle: 50 mm never reaches the feed: 2·√(25 / 50) s.
  EXPECT_NEAR(timeOf("G21 G90 G1 X50 F6000\nM2\n", lim).total_s, 2 * std::sqrt(0.5), 1e-9);
  // Per-axis rapids (no acceleration): X 300 at 6000 and Y 120 at 2000 mm/min move at once:
  // the slower axis, Y, takes 3.6 s (X alone 3 s, the vector rate 0.65 s).
  MachineLimits r;
  r.rapidRate = 30000;
  r.axisRapid = Vec3d(6000, 2000, 3000);
  EXPECT_NEAR(timeOf("G21 G90 G0 X300 Y120\nM2\n", r).total_s, 3.6, 1e-9);
  // A dogleg machine goes up 50 mm first (Z 3000 mm/min: 1 s), then across at Z50 (X 300 at
  // 6000: 3 s), then down 50 mm (1 s); moving all axes at once it is the X time, 3 s.
  const std::string dog = "G21 G90 G0 X0 Y0 Z0\nG0 X300 Z50\nG0 X0 Z0\nM2\n";
  EXPECT_NEAR(timeOf(dog, r).total_s, 3 + 3, 1e-9);
  r.rapidDogleg = true;
  EXPECT_NEAR(timeOf(dog, r).total_s, (1 + 3) + (3 + 1), 1e-9);
}

TEST(MachineProfile, TimePerOperationHeading) {
  MachineLimits lim;
  lim.toolChangeSeconds = 6;
  const CycleTime t = timeOf(
      "G21 G90\n(header comment)\n(Roughing)\nT1 M6\nG1 X100 F6000\n(Finishing)\nG1 X0\n"
      "T2 M6\n(Drill)\nG1 Y60 F3600\nM2\n",
      lim);
  ASSERT_EQ(t.operations.size(), 3u);
  EXPECT_EQ(t.operations[0].name, "Roughing");
  EXPECT_EQ(t.operations[0].tool, 1);
  EXPECT_EQ(t.operations[0].line, 3);
  EXPECT_NEAR(t.operations[0].seconds, 6 + 1, 1e-9);  // the change and 100 mm at 100 mm/s
  EXPECT_EQ(t.operations[1].name, "Finishing");
  EXPECT_NEAR(t.operations[1].seconds, 1, 1e-9);
  EXPECT_EQ(t.operations[2].name, "Drill");  // the heading right after the change names it
  EXPECT_EQ(t.operations[2].tool, 2);
  EXPECT_NEAR(t.operations[2].seconds, 6 + 1, 1e-9);
  double sum = 0;
  for (const auto& o : t.operations) sum += o.seconds;
  EXPECT_NEAR(sum, t.total_s, 1e-9);
}
