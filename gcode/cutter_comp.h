#pragma once
// Cutter radius compensation (G41/G42, G41.1/G42.1) with LinuxCNC's semantics, so a program
// posted with "in control" or "wear" compensation is simulated along the path the controller
// really cuts. Ported in behaviour (not in code) from LinuxCNC's interp_convert.cc
// (convert_straight_comp1/2, convert_arc_comp1/2, convert_cutter_compensation_on/off) and
// interp_queue.cc (the move queue, move_endpoint_and_flush):
//  * the entry move (the first move after G41/G42) ends one radius to the side of its
//    programmed end, perpendicular to the move; an entry arc becomes an arc tangent to the
//    cutter at its start;
//  * every later move ends tangent to the programmed path at its programmed end; an outside
//    (convex) corner gets an arc of the tool radius about the programmed corner; an inside
//    (concave) corner trims the previous compensated move back to the intersection, which is
//    why a move is held in a queue until the next one is known (non-motion blocks between
//    them do not flush it; a dwell waits in the queue as LinuxCNC's does);
//  * G40 (and a program stop) ends the last move at its compensated end; the next move starts
//    there and must be straight;
//  * LinuxCNC's refusals are errors naming the line: an entry move not longer than the radius,
//    a tool too big for an inside arc, a concave corner that the tool cannot reach without
//    gouging (the trimmed move would run backwards).
// Geometry is in the interpreter's machine frame (mm); the compensation plane is XY (G17) or
// XZ (G18; LinuxCNC's order: first axis Z, second X). Positions are the tool centre on the
// plane (LinuxCNC's mill tools, orientation 0).
#include <string>
#include <vector>

#include "core/math.h"
#include "gcode/move.h"

namespace voxcam::gcode {

enum class CompSide : uint8_t { Off, Left, Right };

class CutterComp {
 public:
  // One output of the queue: a motion, or a dwell that waited behind one.
  struct Out {
    Move move;
    double dwellSeconds = -1;  // >= 0: a dwell (move unused)
  };

  explicit CutterComp(const std::string& file) : file_(file) {}
  void reset();  // a new run: off, queue empty

  bool on() const { return side_ != CompSide::Off; }
  // Compensated motion: on with a non-zero radius (a zero radius leaves the path unchanged).
  bool moving() const { return on() && radius_ > 0; }
  // After the entry move: unspecified or incremental in-plane axes are read from the
  // programmed point, not the tool's (LinuxCNC find_ends).
  bool middle() const { return moving() && !firstMove_; }
  bool firstMove() const { return firstMove_; }
  double radius() const { return radius_; }
  CompSide side() const { return side_; }
  Plane plane() const { return plane_; }
  const Vec4d& programmed() const { return prog_; }
  bool queued() const { return !queue_.empty(); }

  // G41/G42: `radius` from the tool's diameter; negative swaps the side (LinuxCNC). `unitMm`
  // is the program unit (1 or 25.4): LinuxCNC's tolerances are in program units.
  void start(CompSide side, double radius, Plane plane, double unitMm);
  // A straight move (tmpl.kind Rapid or Feed; its line, feed, tool … are copied) to the
  // programmed end `end`. `current` is the tool's (compensated) position and becomes the new
  // one. Moves that are final are appended to `out`.
  void straight(const Move& tmpl, const Vec4d& end, Vec4d& current, std::vector<Out>& out);
  // An arc to the programmed end with centre (ca, cb) on the plane (computed by the caller from
  // the tool's position for the entry arc, from the programmed start otherwise) and LinuxCNC's
  // signed turn count (> 0 counter-clockwise, |turn| = P).
  void arc(const Move& tmpl, const Vec4d& end, double ca, double cb, int turn, Vec4d& current,
           std::vector<Out>& out);
  void dwell(int line, double seconds, std::vector<Out>& out);
  // Flushes the queue with the last move ending where the tool is (G40, M0/M1/M2/M30/M60).
  void flush(const Vec4d& current, int line, std::vector<Out>& out);
  // G40: flush, then off. Returns the programmed point when compensation was moving (the
  // interpreter's current point becomes it; the tool stays where it is), else `current`.
  Vec4d stop(const Vec4d& current, int line, std::vector<Out>& out);

 private:
  struct Queued {
    Move move;               // compensated; `to` is moved by later corners
    double du = 0, dv = 0;   // straights: direction of the move as programmed
    double originalSweep = 0;  // arcs: the sweep when queued (0: not checked)
    int turn = 0;            // arcs: LinuxCNC's signed turn count
    double dwellSeconds = -1;
  };
  [[noreturn]] void fail(const std::string& msg, int line) const;
  bool toolInsideArc(int turn) const;
  double u(const Vec4d& p) const { return p[a_]; }
  double v(const Vec4d& p) const { return p[b_]; }
  Vec4d withPlane(Vec4d p, double pu, double pv) const {
    p[a_] = pu;
    p[b_] = pv;
    return p;
  }
  void enqueueStraight(const Move& tmpl, double du, double dv, const Vec4d& to);
  void enqueueArc(const Move& tmpl, double sweep, const Vec4d& to, double ca, double cb, int turn);
  void dequeue(std::vector<Out>& out);
  void moveEndpointAndFlush(double x, double y, int line, std::vector<Out>& out);
  void setEndpoint(double x, double y) {
    endpoint_[0] = x;
    endpoint_[1] = y;
    endpointValid_ = true;
  }

  const std::string& file_;
  CompSide side_ = CompSide::Off;
  double radius_ = 0;
  Plane plane_ = Plane::XY;
  int a_ = 0, b_ = 1, n_ = 2;  // plane axes: first, second, normal
  double unitMm_ = 1;
  bool firstMove_ = true;
  Vec4d prog_ = Vec4d::Zero();  // the programmed point (LinuxCNC program_x/y/z)
  std::vector<Queued> queue_;
  double endpoint_[2] = {0, 0};  // start of the queued moves (LinuxCNC set_endpoint)
  bool endpointValid_ = false;
};

// LinuxCNC find_turn: the signed angle (rad, > 0 counter-clockwise) swept from (x1, y1) to
// (x2, y2) about (cx, cy) with `turn` (signed) full or partial turns.
double arcSweep(double x1, double y1, double cx, double cy, int turn, double x2, double y2);

}  // namespace voxcam::gcode
