#include "gcode/cutter_comp.h"

#include <cmath>

#include "core/errors.h"

namespace voxcam::gcode {
namespace {

constexpr double kHalfPi = kPi / 2;
constexpr double kConcaveCorner = 0.05;  // rad, LinuxCNC TOLERANCE_CONCAVE_CORNER
constexpr double kEqual = 1e-6;          // LinuxCNC TOLERANCE_EQUAL
// LinuxCNC CENTER_ARC_RADIUS_TOLERANCE_{INCH,MM}: the radius mismatch allowed on an entry arc.
constexpr double kCenterArcTolInch = 2 * 0.001 * 1.4142135623730951;
constexpr double kCenterArcTolMm = 2 * 0.01 * 1.4142135623730951;

}  // namespace

double arcSweep(double x1, double y1, double cx, double cy, int turn, double x2, double y2) {
  if (turn == 0) return 0.0;
  double alpha = std::atan2(y1 - cy, x1 - cx);
  double beta = std::atan2(y2 - cy, x2 - cx);
  if (turn > 0) {
    if (beta <= alpha) beta += 2 * kPi;
    return beta - alpha + (turn - 1) * 2 * kPi;
  }
  if (alpha <= beta) alpha += 2 * kPi;
  return beta - alpha + (turn + 1) * 2 * kPi;
}

void CutterComp::reset() {
  side_ = CompSide::Off;
  radius_ = 0;
  firstMove_ = true;
  queue_.clear();
  endpointValid_ = false;
}

void CutterComp::fail(const std::string& msg, int line) const {
  throw InputError(msg, SourceLocation{file_, line, 0});
}

bool CutterComp::toolInsideArc(int turn) const {
  return (side_ == CompSide::Left && turn > 0) || (side_ == CompSide::Right && turn < 0);
}

void CutterComp::start(CompSide side, double radius, Plane plane, double unitMm) {
  if (radius < 0) {
    radius = -radius;
    side = side == CompSide::Left ? CompSide::Right : CompSide::Left;
  }
  side_ = side;
  radius_ = radius;
  plane_ = plane;
  unitMm_ = unitMm;
  if (plane == Plane::ZX) {
    a_ = 2, b_ = 0, n_ = 1;
  } else {
    a_ = 0, b_ = 1, n_ = 2;
  }
  firstMove_ = true;
}

void CutterComp::enqueueStraight(const Move& tmpl, double du, double dv, const Vec4d& to) {
  Queued q;
  q.move = tmpl;
  q.move.to = to;
  q.du = du;
  q.dv = dv;
  queue_.push_back(q);
}

void CutterComp::enqueueArc(const Move& tmpl, double sweep, const Vec4d& to, double ca,
                            double cb, int turn) {
  Queued q;
  q.move = tmpl;
  q.move.kind = MoveKind::Arc;
  q.move.to = to;
  q.move.plane = plane_;
  q.move.center[a_] = ca;
  q.move.center[b_] = cb;
  q.move.cw = turn < 0;
  q.move.turns = std::abs(turn) - 1;
  q.originalSweep = sweep;
  q.turn = turn;
  queue_.push_back(q);
}

void CutterComp::dequeue(std::vector<Out>& out) {
  endpointValid_ = false;
  for (Queued& q : queue_) out.push_back(Out{q.move, q.dwellSeconds});
  queue_.clear();
}

void CutterComp::dwell(int line, double seconds, std::vector<Out>& out) {
  Queued q;
  q.move.line = line;
  q.dwellSeconds = seconds;
  if (queue_.empty()) {
    out.push_back(Out{q.move, seconds});
    return;
  }
  queue_.push_back(q);
}

// Every queued move ends at (x, y) on the plane (there may be several: into a concave corner,
// up and back down, then on), then the queue is issued. A straight whose new direction opposes
// its programmed one, or an arc that would sweep further than it did, means the tool cannot
// reach the corner without gouging.
void CutterComp::moveEndpointAndFlush(double x, double y, int line, std::vector<Out>& out) {
  if (queue_.empty()) return;
  for (Queued& q : queue_) {
    if (q.dwellSeconds >= 0) continue;
    Move& m = q.move;
    if (m.kind == MoveKind::Arc) {
      const double ca = m.center[a_], cb = m.center[b_];
      const double r1 = std::hypot(u(m.to) - ca, v(m.to) - cb);
      const double r2 = std::hypot(x - ca, y - cb);
      const double l2 = arcSweep(endpoint_[0], endpoint_[1], ca, cb, q.turn, x, y);
      if (std::fabs(r1 - r2) > 0.01 * unitMm_)
        fail("cutter compensation generated an arc with mismatched radii (r1 " +
                 std::to_string(r1) + ", r2 " + std::to_string(r2) + " mm)",
             m.line);
      // LinuxCNC compares the sweeps with .0254 (mm) or .001 (inch) rad of slack.
      const double slack = unitMm_ == 1.0 ? 0.0254 : 0.001;
      if (q.originalSweep != 0.0 && endpointValid_ &&
          std::fabs(l2) > std::fabs(q.originalSweep) + slack)
        fail("arc move in concave corner cannot be reached by the tool without gouging "
             "(cutter compensation)",
             line);
    } else {
      const double dot = q.du * (x - endpoint_[0]) + q.dv * (y - endpoint_[1]);
      if (endpointValid_ && dot < 0)
        fail(std::string(m.kind == MoveKind::Rapid ? "straight traverse" : "straight feed") +
                 " in concave corner cannot be reached by the tool without gouging (cutter "
                 "compensation; the move of line " +
                 std::to_string(m.line) + " would run backwards)",
             line);
    }
    m.to = withPlane(m.to, x, y);
  }
  dequeue(out);
  setEndpoint(x, y);
}

void CutterComp::flush(const Vec4d& current, int line, std::vector<Out>& out) {
  if (!moving() || firstMove_) {
    dequeue(out);
    return;
  }
  moveEndpointAndFlush(u(current), v(current), line, out);
  dequeue(out);
}

Vec4d CutterComp::stop(const Vec4d& current, int line, std::vector<Out>& out) {
  Vec4d next = current;
  if (moving() && !firstMove_) {
    flush(current, line, out);
    next = withPlane(current, u(prog_), v(prog_));
  }
  side_ = CompSide::Off;
  firstMove_ = true;
  return next;
}

void CutterComp::straight(const Move& tmpl, const Vec4d& end, Vec4d& current,
                          std::vector<Out>& out) {
  const int line = tmpl.line;
  const double r = radius_;
  const double cx = u(current), cy = v(current);
  const double px = u(end), py = v(end);
  if (firstMove_) {
    // Entry move: ends one radius to the side of the programmed end, perpendicular to itself.
    if (std::hypot(px - cx, py - cy) <= r)
      fail("length of cutter compensation entry move is not greater than the tool radius", line);
    const double alpha =
        std::atan2(py - cy, px - cx) + (side_ == CompSide::Left ? kHalfPi : -kHalfPi);
    const Vec4d to = withPlane(end, px + r * std::cos(alpha), py + r * std::sin(alpha));
    setEndpoint(cx, cy);
    enqueueStraight(tmpl, std::cos(alpha), std::sin(alpha), to);
    firstMove_ = false;
    current = to;
    prog_ = end;
    return;
  }
  const double opx = u(prog_), opy = v(prog_);
  Vec4d to;
  if (py == opy && px == opx) {
    // No motion on the plane (a Z move in G17): the tool stays where it is on the plane.
    to = withPlane(end, cx, cy);
    enqueueStraight(tmpl, 0, 0, to);
  } else {
    double theta = std::atan2(cy - opy, cx - opx);  // from the programmed point to the tool
    double alpha = std::atan2(py - opy, px - opx);  // the programmed move
    double beta, gamma;
    if (side_ == CompSide::Left) {
      if (theta < alpha) theta += 2 * kPi;
      beta = theta - alpha - kHalfPi;
      gamma = kHalfPi;
    } else {
      if (alpha < theta) alpha += 2 * kPi;
      beta = alpha - theta - kHalfPi;
      gamma = -kHalfPi;
    }
    const double endX = px + r * std::cos(alpha + gamma), endY = py + r * std::sin(alpha + gamma);
    const double midX = opx + r * std::cos(alpha + gamma), midY = opy + r * std::sin(alpha + gamma);
    const Queued* front = queue_.empty() ? nullptr : &queue_.front();
    const bool frontArc = front && front->dwellSeconds < 0 && front->move.kind == MoveKind::Arc;
    bool concave;
    if (beta < -kConcaveCorner || beta > kPi + kConcaveCorner) {
      concave = true;
    } else if (beta > kPi - kConcaveCorner && frontArc &&
               ((side_ == CompSide::Right && front->turn > 0) ||
                (side_ == CompSide::Left && front->turn < 0))) {
      // An "h": over the round part, then up beside the straight one: stay outside.
      concave = true;
    } else {
      concave = false;
    }
    if (!concave && beta > kConcaveCorner) {
      // Outside corner: an arc of the tool radius about the programmed corner (a rapid goes
      // straight to the arc's end: there is no arc traverse).
      moveEndpointAndFlush(cx, cy, line, out);
      Vec4d cornerTo = withPlane(current, midX, midY);
      cornerTo[3] = end[3];  // LinuxCNC: the rotary motion happens on the corner
      if (tmpl.kind == MoveKind::Rapid)
        enqueueStraight(tmpl, 0, 0, cornerTo);
      else
        enqueueArc(tmpl, 0.0, cornerTo, opx, opy, side_ == CompSide::Left ? -1 : 1);
      dequeue(out);
      setEndpoint(midX, midY);
    } else if (concave) {
      if (!frontArc) {
        // Line to line: the previous move ends where the two offset lines meet.
        const double halfCorner = (beta + kPi) / 2.0;
        if (halfCorner == 0.0)
          fail("zero degree inside corner is invalid for cutter compensation", line);
        const double retreat = r / std::tan(halfCorner);
        moveEndpointAndFlush(cx + retreat * std::cos(theta + gamma),
                             cy + retreat * std::sin(theta + gamma), line, out);
      } else {
        // Arc to line: the compensated arc ends where it meets the offset line.
        const Queued& prev = *front;
        const double pca = prev.move.center[a_], pcb = prev.move.center[b_];
        const double oldRad = std::hypot(pcb - v(prev.move.to), pca - u(prev.move.to));
        const double baseDir = std::atan2(py - opy, px - opx);
        const double th = prev.turn > 0 ? baseDir + kHalfPi : baseDir - kHalfPi;
        const double phi = std::atan2(pcb - opy, pca - opx);
        const bool inside = toolInsideArc(prev.turn);
        const double oldRadUncomp = inside ? oldRad + r : oldRad - r;
        const double d = oldRadUncomp * std::cos(th - phi);
        const double l = (inside ? d - r : d + r) / oldRad;
        if (l > 1.0 || l < -1.0)
          fail("arc to straight motion makes a corner the compensated tool can't fit in "
               "without gouging",
               line);
        const bool plus = inside ? prev.turn <= 0 : prev.turn > 0;
        const double angle = (plus ? std::acos(l) : -std::acos(l)) + th + kPi;
        moveEndpointAndFlush(pca + oldRad * std::cos(angle), pcb + oldRad * std::sin(angle), line,
                             out);
      }
    } else {
      // Collinear lines or a tangent arc to line: nothing to adjust.
      dequeue(out);
      setEndpoint(cx, cy);
    }
    to = withPlane(end, endX, endY);
    enqueueStraight(tmpl, px - opx, py - opy, to);
  }
  current = to;
  prog_ = end;
}

void CutterComp::arc(const Move& tmpl, const Vec4d& end, double ca, double cb, int turn,
                     Vec4d& current, std::vector<Out>& out) {
  const int line = tmpl.line;
  const double r = radius_;
  const double cx = u(current), cy = v(current);
  double ex = u(end), ey = v(end);
  const double spiralTol = unitMm_ == 1.0 ? kCenterArcTolMm : kCenterArcTolInch * unitMm_;
  if (firstMove_) {
    if (toolInsideArc(turn) && std::hypot(ca - cx, cb - cy) <= r)
      fail("tool radius not less than arc radius with cutter compensation", line);
    // Entry arc: the caller's centre is the programmed arc's, computed from the tool's
    // position; the compensated arc keeps the cutter tangent to it.
    if (std::hypot(ex - cx, ey - cy) <= r)
      fail("radius of cutter compensation entry arc is not greater than the tool radius", line);
    const double gamma = toolInsideArc(turn) ? std::atan2(cb - ey, ca - ex)
                                             : std::atan2(ey - cb, ex - ca);
    firstMove_ = false;
    prog_ = end;
    ex += r * std::cos(gamma);
    ey += r * std::sin(gamma);
    const double bLen = std::hypot(cy - ey, cx - ex) / 2.0;
    const double abAng = std::atan2(cb - ey, ca - ex);
    const double aAng = std::atan2(cy - ey, cx - ex) - abAng;
    if (std::fabs(std::cos(aAng)) < kEqual)
      fail("tool radius not less than arc radius with cutter compensation", line);
    const double cLen = bLen / std::cos(aAng);
    const double nca = ex + cLen * std::cos(abAng), ncb = ey + cLen * std::sin(abAng);
    if (std::fabs(std::hypot(nca - ex, ncb - ey) - std::hypot(nca - cx, ncb - cy)) > spiralTol)
      fail("cutter compensation of the entry arc failed (radii differ)", line);
    const Vec4d to = withPlane(end, ex, ey);
    enqueueArc(tmpl, arcSweep(cx, cy, nca, ncb, turn, ex, ey), to, nca, ncb, turn);
    current = to;
    return;
  }
  const double opx = u(prog_), opy = v(prog_);
  const double arcRadius = std::hypot(ca - ex, cb - ey);
  double theta = std::atan2(cy - opy, cx - opx);
  theta = side_ == CompSide::Left ? theta - kHalfPi : theta + kHalfPi;
  double delta = std::atan2(cb - opy, ca - opx);
  const double alpha = turn > 0 ? delta - kHalfPi : delta + kHalfPi;
  double beta = side_ == CompSide::Left ? theta - alpha : alpha - theta;
  beta = beta > 1.5 * kPi ? beta - 2 * kPi : beta < -kHalfPi ? beta + 2 * kPi : beta;
  const bool inside = toolInsideArc(turn);
  double gamma;
  if (inside) {
    gamma = std::atan2(cb - ey, ca - ex);
    if (arcRadius <= r)
      fail("tool radius not less than arc radius with cutter compensation", line);
  } else {
    gamma = std::atan2(ey - cb, ex - ca);
    delta += kPi;
  }
  const double newX = ex + r * std::cos(gamma), newY = ey + r * std::sin(gamma);
  const Vec4d to = withPlane(end, newX, newY);
  const double sweep = arcSweep(opx, opy, ca, cb, turn, ex, ey);
  if (beta < -kConcaveCorner || beta > kPi + kConcaveCorner ||
      (std::fabs(beta - kPi) < kConcaveCorner && !inside)) {
    // Concave: the previous move ends where it meets this compensated arc.
    const Queued* front = queue_.empty() ? nullptr : &queue_.front();
    const bool frontArc = front && front->dwellSeconds < 0 && front->move.kind == MoveKind::Arc;
    double midX, midY;
    if (!frontArc) {
      const double cyy = arcRadius * std::sin(beta - kHalfPi);
      double dist, angle;
      if (inside) {
        dist = arcRadius - r;
        const double l = (cyy + r) / dist;
        if (l > 1.0 || l < -1.0)
          fail("arc move in concave corner cannot be reached by the tool without gouging", line);
        angle = turn > 0 ? theta + std::asin(l) : theta - std::asin(l);
      } else {
        dist = arcRadius + r;
        const double l = (cyy - r) / dist;
        if (l > 1.0 || l < -1.0)
          fail("arc move in concave corner cannot be reached by the tool without gouging", line);
        angle = turn > 0 ? theta + kPi - std::asin(l) : theta + kPi + std::asin(l);
      }
      midX = ca + dist * std::cos(angle);
      midY = cb + dist * std::sin(angle);
    } else {
      const Queued& prev = *front;
      const double pca = prev.move.center[a_], pcb = prev.move.center[b_];
      const double oldRad = std::hypot(pcb - v(prev.move.to), pca - u(prev.move.to));
      const double newRad = inside ? arcRadius - r : arcRadius + r;
      const double arcCC = std::hypot(pcb - cb, pca - ca);
      if (oldRad == 0 || arcCC == 0)
        fail("arc to arc motion is invalid because the arcs have the same center", line);
      const double ac = (oldRad * oldRad + arcCC * arcCC - newRad * newRad) / (2 * oldRad * arcCC);
      if (ac > 1.0 || ac < -1.0)
        fail("arc to arc motion makes a corner the compensated tool can't fit in without "
             "gouging",
             line);
      const double pullback = std::acos(ac);
      const double ccDir = std::atan2(cb - pcb, ca - pca);
      double dir;
      if (toolInsideArc(prev.turn)) dir = turn > 0 ? ccDir + pullback : ccDir - pullback;
      else dir = turn > 0 ? ccDir - pullback : ccDir + pullback;
      midX = pca + oldRad * std::cos(dir);
      midY = pcb + oldRad * std::sin(dir);
    }
    moveEndpointAndFlush(midX, midY, line, out);
    enqueueArc(tmpl, sweep, to, ca, cb, turn);
  } else if (beta > kConcaveCorner) {
    // Convex: an arc of the tool radius about the programmed corner first.
    const double midX = opx + r * std::cos(delta), midY = opy + r * std::sin(delta);
    dequeue(out);
    Vec4d cornerTo = withPlane(current, midX, midY);
    cornerTo[3] = end[3];
    enqueueArc(tmpl, 0.0, cornerTo, opx, opy, side_ == CompSide::Left ? -1 : 1);
    dequeue(out);
    setEndpoint(midX, midY);
    enqueueArc(tmpl, sweep, to, ca, cb, turn);
  } else {
    // Tangent: nothing to adjust.
    dequeue(out);
    setEndpoint(cx, cy);
    enqueueArc(tmpl, sweep, to, ca, cb, turn);
  }
  current = to;
  prog_ = end;
}

}  // namespace voxcam::gcode
