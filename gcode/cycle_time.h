#pragma once
// Cycle-time estimate of a Move stream: feeds at F, G93 moves at their inverse time, rapids at the
// machine's rapid rate, arcs by arc length, tool changes and dwells; with an acceleration limit a
// trapezoidal speed profile per move with junction speeds from a bounded look-ahead (streaming).
#include <deque>
#include <map>
#include <string>
#include <vector>

#include "gcode/move.h"

namespace voxcam::gcode {

struct MachineLimits {
  // Vector rate along a rapid's XYZ path (mm/min), not per axis: a diagonal rapid takes
  // length/rapidRate. A rapid that also turns A is slowed so A stays within rotaryRapidDegPerMin.
  double rapidRate = 5000;
  double maxFeed = 0;  // mm/min; programmed feeds above are clamped; 0 = no clamp
  double accel = 0;    // mm/s² (deg/s² for A-only moves); 0 = infinite
  double toolChangeSeconds = 5;
  double rotaryRapidDegPerMin = 3600;
  double junctionDeviation = 0.01;  // mm, grbl's junction deviation (accel > 0 only)
  // Per-axis rapid rates X, Y, Z (mm/min; 0 = only the vector rate): every axis moves at once,
  // so a rapid takes at least max |Δk| / rate_k (machine profile, machine_profile.h).
  Vec3d axisRapid = Vec3d::Zero();
  // Rapids as a "dogleg" machine moves them: up to the higher end's Z, across, then down (as the
  // collision check does, SimulationOptions::rapidDogleg); else every axis at once.
  bool rapidDogleg = false;
};

// The time between two operation boundaries: a tool change, or a comment-only line after
// motion (posts head each operation with one, "(2D Adaptive1)"); named by that comment, else
// "T<n>".
struct OperationTime {
  std::string name;
  int tool = 0;
  int line = 0;  // where it starts (the heading or the tool change)
  double seconds = 0;
};

struct CycleTime {
  double total_s = 0, rapid_s = 0, feed_s = 0, toolChange_s = 0, dwell_s = 0;
  // Motion time of the moves cut with each tool plus the change to it (tool 0 = none loaded).
  std::map<int, double> perTool_s;
  std::vector<OperationTime> operations;
};

// Streams moves (a MoveSink): memory is bounded by the look-ahead window, not by the program.
// Feed moves use their XYZ length at F (an A-only move |ΔA| at F deg/min, as LinuxCNC); arcs their
// helix length, with accel also capped at √(accel·r). With accel > 0 the speed at a junction is
// limited by grbl's junction-deviation formula v = √(a·δ·s/(1−s)), s = sin(θ/2), θ the angle
// between the two directions, and by stopping at the end of the program, at tool changes and
// dwells. Throws InputError (line) for a feed move without a feed rate.
class CycleTimeEstimator : public MoveSink {
 public:
  explicit CycleTimeEstimator(MachineLimits limits = {});
  void onMove(const Move& m) override;
  void onToolChange(int line, int tool) override;
  void onDwell(int line, double seconds) override;
  void onComment(int line, const std::string& text) override;
  // Plans what is still in the look-ahead to a stop and returns the totals; more moves may follow.
  const CycleTime& finish();

 private:
  struct Segment {
    double length;        // mm (deg for A-only)
    double vmax;          // mm/s
    double junctionMax;   // mm/s, entry junction limit
    double plannedEntry;  // from the backward pass
    Vec3d dirIn, dirOut;  // unit tangents at start and end (zero: undefined, forces a stop)
    int tool;
    int op;
    bool rapid;
  };
  void planBackward();
  void commitFront(size_t count);
  void stop();  // the machine comes to rest (tool change, dwell, end)
  void addTime(bool rapid, int tool, int op, double s);
  int currentOp(int line);  // opens an operation when none is open

  MachineLimits lim_;
  CycleTime t_;
  std::deque<Segment> buf_;
  double bufLen_ = 0;  // total length buffered
  double maxV_ = 0;    // fastest speed seen (mm/s): sets the look-ahead distance
  double vExit_ = 0;   // speed at the end of the last committed segment
  Vec3d lastDir_ = Vec3d::Zero();
  bool haveLast_ = false;
  int tool_ = 0;
  int op_ = -1;             // the open operation (index into t_.operations)
  bool movedInOp_ = false;
  std::string heading_;     // the last comment-only line since the last motion
  int headingLine_ = 0;
};

// Convenience: the whole list.
CycleTime estimateCycleTime(const MoveList& moves, const MachineLimits& limits = {});

}  // namespace voxcam::gcode
