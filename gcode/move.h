#pragma once
// Move: one canonical motion. Planner output and parsed programs meet here; the simulator
// consumes a stream of these. Units mm and degrees; positions are the tool tip in the program's
// work frame (INTERFACES.md `voxcam gcode moves`).
#include <cstdint>
#include <string>
#include <vector>

#include "core/math.h"

namespace voxcam::gcode {

enum class MoveKind : uint8_t { Rapid, Feed, Arc };
enum class Plane : uint8_t { XY, ZX, YZ };

struct Move {
  MoveKind kind = MoveKind::Feed;
  int line = 0;                 // 1-based source line (0 = generated)
  Vec4d from = Vec4d::Zero();   // x, y, z, a (deg)
  Vec4d to = Vec4d::Zero();
  // B (about Y) and C (about Z), degrees, as the program commands them; zero in a program
  // without B/C words (the simulator takes one rotary axis: simulator/rotary.h).
  Vec2d fromBC = Vec2d::Zero();
  Vec2d toBC = Vec2d::Zero();
  double feed = 0;              // mm/min (G94); deg/min for a move that turns only rotary axes;
                                // for G93 the interpreter stores the equivalent
  bool inverseTime = false;     // programmed in G93
  int tool = 0;                 // tool number in the spindle
  double spindle = 0;           // rpm, signed: > 0 M3, < 0 M4, 0 stopped
  // Arcs only:
  Vec3d center = Vec3d::Zero(); // in the arc's plane; the third coordinate is the start's
  Plane plane = Plane::XY;
  bool cw = false;              // G2: clockwise seen from the plane normal's + end (+Z for XY,
                                // +Y for ZX, +X for YZ; LinuxCNC's sense, rotation < 0)
  int turns = 0;                // extra full turns (P word - 1)
  double toolLengthOffset = 0;  // active G43 offset, mm (informational)
  // The first motion of a program starts from the assumed machine start position, not from a
  // known one: a simulator must not count material removed on the way from there (gouge).
  bool fromUnknown = false;
};

using MoveList = std::vector<Move>;

// A sink of moves: the interpreter streams into one so memory does not grow with the file.
class MoveSink {
 public:
  virtual ~MoveSink() = default;
  virtual void onMove(const Move& m) = 0;
  // Non-motion events the simulator and cycle-time estimator care about.
  virtual void onToolChange(int /*line*/, int /*tool*/) {}
  virtual void onDwell(int /*line*/, double /*seconds*/) {}
  // A line holding only a comment: posts write operation headings so ("(2D Adaptive1)").
  virtual void onComment(int /*line*/, const std::string& /*text*/) {}
};

class MoveCollector : public MoveSink {
 public:
  void onMove(const Move& m) override { moves.push_back(m); }
  MoveList moves;
};

}  // namespace voxcam::gcode
