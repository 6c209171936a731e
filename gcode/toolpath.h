#pragma once
// Toolpath: what the planners produce and the posts write — ordered points per operation with
// motion type, plus the operation's tool, feeds and spindle.
#include <string>
#include <vector>

#include "core/math.h"

namespace voxcam::gcode {

enum class PointKind : uint8_t { Rapid, Feed, Plunge };

struct ToolpathPoint {
  Vec4d p = Vec4d::Zero();  // x, y, z, a (deg)
  PointKind kind = PointKind::Feed;
};

struct Operation {
  std::string name;           // "rough", "finish"
  int tool = 1;
  std::string toolSpec;       // TOOL string (INTERFACES.md), written as a header comment
  double feed = 1000;         // mm/min
  double plungeFeed = 300;    // mm/min
  double spindle = 10000;     // rpm
  bool coolant = false;
  bool rotary = false;        // uses A
  std::vector<ToolpathPoint> points;
};

struct Toolpath {
  std::string name;
  double safeZ = 10;          // mm, retract height between operations
  std::vector<Operation> operations;
};

}  // namespace voxcam::gcode
