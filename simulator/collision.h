#pragma once
// Collision checking (issue 20): the tool assembly (core/cutter.h ToolAssembly) against the stock
// and the fixtures, every primitive of every move, with the clearance and the needed stick-out.
// The element math is collision_impl.h (one VOXCAM_HD source for the CPU loop here and the CUDA
// kernel in removal_cuda.cu); Simulation drives it (simulation.h says when and in which order).
//
// Classes (INTERFACES.md metrics.json "collisions"): holder, spindle (any contact with the stock
// or a fixture: a crash), shank, neck (contact with stock the flutes did not remove), rapid (a
// rapid that removed material), fixture (any tool part touching a fixture), travel (the machine's
// limits: not produced here, see Collisions::addTravel).
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/cutter.h"
#include "core/math.h"
#include "simulator/collision_impl.h"
#include "simulator/removal_impl.h"
#include "simulator/stock.h"

namespace voxcam::simulator {

using detail::CheckResult;
using detail::CheckShape;

// The checked parts of a cutter's assembly in the tool frame: holder and spindle segments, the
// shank from the flute (or neck) top to the stick-out, the neck. `withCutter` adds the flutes
// (fixture checks). Throws InputError when a tool has more than kMaxParts parts.
CheckShape makeCheckShape(const Cutter& cutter, bool withCutter);

// CPU evaluation of n primitives against the target grid `g` (read only) whose material lies in
// [mlo, mhi] within radius mr of X: fills out[0..n) (OpenMP over primitives' bricks). Shapes and
// tools are indexed by CutPrimitive::tool.
void checkCpu(const detail::StockView& g, const double* mlo, const double* mhi, double mr,
              const CheckShape* shapes, const detail::ToolShape* tools,
              const detail::CutPrimitive* prims, size_t n, double horizon, CheckResult* out);
void clearResults(CheckResult* out, size_t n);

// Class names in metrics.json order.
const char* collisionClassName(int cls);  // 0..4 as collision_impl.h, 5 rapid, 6 fixture, 7 travel
constexpr int kClassRapid = 5, kClassFixture = 6, kClassTravel = 7, kNumClasses = 8;

struct CollisionEvent {
  std::string cls;   // holder | spindle | shank | neck | rapid | fixture | travel
  std::string tool;  // "T1" ("T?" for a single tool serving every number: "all")
  std::string part;  // fixture events: the tool part that touched it (holder, flutes, ...)
  int line = 0;
  uint32_t move = 0;  // index into the simulation's moves (travel: 0)
  Vec3d at = Vec3d::Zero();
  double depthMm = 0;    // penetration (mm); 0 where not measured (rapid, travel)
  double volumeMm3 = 0;  // overlap volume (mm³, to a voxel's resolution)
  std::string message;
};

struct ToolClearance {
  std::optional<double> holder, shank;   // smallest gap within the horizon (mm, ≥ 0)
  int line = 0;                          // where the holder's (else the shank's) minimum is
  std::optional<double> neededStickout;  // mm; see collision_impl.h
  double stickout = 0;
  bool hasHolder = false;
};

// The collision result of a simulation: events (one per move and class, deepest first within a
// move), per-tool clearance and needed stick-out.
class Collisions {
 public:
  std::vector<CollisionEvent> events;
  std::map<std::string, ToolClearance> perTool;  // "T1" -> ...
  double horizonMm = 0;
  size_t maxEvents = 1000;  // listed; more are counted
  std::map<std::string, size_t> counts;

  void add(CollisionEvent e);
  // Machine-limit events of the G-code issue's machine profile (class "travel").
  void addTravel(int line, const std::string& tool, const Vec3d& at, const std::string& message);
  size_t count() const;
  // The metrics.json block of INTERFACES.md (count, by_class, events, min_clearance_mm,
  // needed_stickout_mm) plus "horizon_mm".
  nlohmann::json toJson() const;
};

}  // namespace voxcam::simulator
