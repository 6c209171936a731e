#pragma once
// A machine profile (--machine MACHINE.json, a scene's `machine` block): what the cycle-time
// model needs (rapid rates, per axis too; acceleration; junction deviation; tool-change time;
// feed clamp), how rapids move (straight, as LinuxCNC moves every axis at once, or "dogleg": Z
// up first, then XY, then Z down), and the travel limits of each axis, checked on every move
// (VERICUT's over-travel check). The JSON form (all keys optional; mm, mm/min, degrees, s):
//   {"name": "VMC-850", "rapid_mm_min": 24000,
//    "axis_rapid": {"x": 24000, "y": 24000, "z": 15000, "a": 7200, "b": 7200, "c": 7200},
//    "max_feed_mm_min": 10000, "accel_mm_s2": 1500, "junction_deviation_mm": 0.01,
//    "tool_change_s": 6, "rapid": "straight" | "dogleg",
//    "travel": {"x": [-400, 400], "y": [-250, 250], "z": [-300, 0], "a": [-120, 120]},
//    "work_offset": [x, y, z]}
// Travel limits are machine coordinates of the tool tip; `work_offset` is where the program's
// zero lies in them (default 0: the limits are in program coordinates).
#include <array>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "gcode/cycle_time.h"
#include "gcode/move.h"

namespace voxcam::gcode {

struct MachineProfile {
  std::string name;
  MachineLimits limits;
  bool rapidDogleg = false;
  // X, Y, Z, A, B, C: [min, max] where limited.
  std::array<std::optional<std::pair<double, double>>, 6> travel;
  Vec3d workOffset = Vec3d::Zero();
};

// Reads MACHINE.json. Throws InputError naming the file and the key ("travel.x: min must be
// below max") for anything malformed, negative or unknown.
MachineProfile readMachineProfile(const std::string& path);
// The same from JSON text (a scene's block); `where` names it in errors.
MachineProfile parseMachineProfile(const std::string& jsonText, const std::string& where);

// One move past a travel limit.
struct TravelEvent {
  int line = 0;
  int tool = 0;  // the tool in the spindle
  char axis = 'X';
  double value = 0;  // the farthest coordinate reached, machine frame (mm or deg)
  double limit = 0;  // the limit passed
  Vec3d at = Vec3d::Zero();  // tip position (program frame) where it is reached
};

// Every move whose path (arcs by their extent) leaves a travel limit: one event per move and
// axis, in program order; at most `maxEvents` kept, `total` counts them all.
std::vector<TravelEvent> checkTravel(const MoveList& moves, const MachineProfile& profile,
                                     size_t maxEvents, size_t* total = nullptr);

}  // namespace voxcam::gcode
