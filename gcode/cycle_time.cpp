#include "gcode/cycle_time.h"

#include <cmath>
#include <cstdio>
#include <string>

#include "core/errors.h"
#include "gcode/arc.h"

namespace voxcam::gcode {

namespace {

// Look-ahead: a segment's plan is final once the moves buffered after it are long enough to stop
// from the fastest speed seen; the buffer never holds more than kMaxWindow segments (then the plan
// is conservative, as grbl's fixed 16-block planner is).
constexpr size_t kMaxWindow = 1 << 16;

// Unit tangent of an arc at parameter t (0 start, 1 end), XYZ.
Vec3d arcTangent(const Move& a, double t) {
  const PlaneAxes ax = planeAxes(a.plane);
  const Vec4d p = arcPointAt(a, t);
  const double sweep = arcSweep(a);
  const double du = p[ax.u] - a.center[ax.u], dv = p[ax.v] - a.center[ax.v];
  Vec3d d = Vec3d::Zero();
  // d/dθ of (cu + r cos θ, cv + r sin θ) is (−dv, du); times the sweep's sign and size.
  d[ax.u] = -dv * sweep;
  d[ax.v] = du * sweep;
  d[ax.n] = a.to[ax.n] - a.from[ax.n];
  const double n = d.norm();
  return n > 1e-12 ? Vec3d(d / n) : Vec3d::Zero();
}

// Time of a trapezoidal/triangular profile over `len` from vi to ve, cruising at most at vmax.
double profileTime(double len, double vi, double ve, double vmax, double a) {
  const double vp2 = (2 * a * len + vi * vi + ve * ve) / 2;
  if (vp2 <= vmax * vmax) {
    const double vp = std::sqrt(vp2);
    return (2 * vp - vi - ve) / a;
  }
  const double dAcc = (vmax * vmax - vi * vi) / (2 * a);
  const double dDec = (vmax * vmax - ve * ve) / (2 * a);
  return (vmax - vi) / a + (vmax - ve) / a + (len - dAcc - dDec) / vmax;
}

}  // namespace

CycleTimeEstimator::CycleTimeEstimator(MachineLimits limits) : lim_(limits) {
  if (!(lim_.rapidRate > 0) || lim_.accel < 0 || lim_.maxFeed < 0 ||
      !(lim_.rotaryRapidDegPerMin > 0) || lim_.toolChangeSeconds < 0 ||
      !(lim_.junctionDeviation >= 0)) {
    throw UsageError("machine limits: rates must be > 0, accel and times >= 0");
  }
}

void CycleTimeEstimator::addTime(bool rapid, int tool, int op, double s) {
  (rapid ? t_.rapid_s : t_.feed_s) += s;
  t_.total_s += s;
  t_.perTool_s[tool] += s;
  if (op >= 0) t_.operations[size_t(op)].seconds += s;
}

int CycleTimeEstimator::currentOp(int line) {
  if (op_ < 0) {
    OperationTime o;
    if (heading_.empty()) {
      char buf[24];  // (snprintf: GCC 12 misfires -Wrestrict on "T" + to_string, PR 105329)
      std::snprintf(buf, sizeof buf, "T%d", tool_);
      o.name = buf;
    } else {
      o.name = heading_;
    }
    o.tool = tool_;
    o.line = heading_.empty() ? line : headingLine_;
    heading_.clear();
    t_.operations.push_back(o);
    op_ = int(t_.operations.size()) - 1;
    movedInOp_ = false;
  }
  return op_;
}

void CycleTimeEstimator::onComment(int line, const std::string& text) {
  if (op_ >= 0 && !movedInOp_) {
    // A heading right after a tool change names that operation.
    t_.operations[size_t(op_)].name = text;
    return;
  }
  if (op_ >= 0 && movedInOp_) op_ = -1;  // the next motion opens a new operation
  heading_ = text;
  headingLine_ = line;
}

void CycleTimeEstimator::onMove(const Move& m) {
  if (lim_.rapidDogleg && m.kind == MoveKind::Rapid) {
    const double top = std::max(m.from[2], m.to[2]);
    const bool across = m.to.head<2>() != m.from.head<2>() || m.to[3] != m.from[3] ||
                        m.toBC != m.fromBC;
    if (across && (m.from[2] < top || m.to[2] < top)) {
      Move leg = m;
      lim_.rapidDogleg = false;  // each leg is a straight rapid
      Vec4d up = m.from;
      up[2] = top;
      Vec4d over = m.to;
      over[2] = top;
      leg.to = up;
      leg.toBC = m.fromBC;
      onMove(leg);
      leg.from = up;
      leg.to = over;
      leg.fromBC = m.fromBC;
      leg.toBC = m.toBC;
      onMove(leg);
      leg.from = over;
      leg.to = m.to;
      leg.fromBC = m.toBC;
      onMove(leg);
      lim_.rapidDogleg = true;
      return;
    }
  }
  const bool rapid = m.kind == MoveKind::Rapid;
  const double dA = std::abs(m.to[3] - m.from[3]);
  const Vec2d dBC = (m.toBC - m.fromBC).cwiseAbs();
  const double dRot = std::max(dA, dBC.maxCoeff());  // the slowest rotary axis
  double len = m.kind == MoveKind::Arc ? arcLength(m) : (m.to.head<3>() - m.from.head<3>()).norm();
  const bool aOnly = len < 1e-12;
  if (aOnly) len = std::sqrt(dA * dA + dBC.squaredNorm());  // deg, feed read as deg/min
  if (len < 1e-12) return;
  const int opIndex = currentOp(m.line);
  movedInOp_ = true;

  double rate;  // length units per minute
  if (rapid) {
    rate = aOnly ? lim_.rotaryRapidDegPerMin : lim_.rapidRate;
    if (!aOnly && dRot > 0) rate = std::min(rate, len / (dRot / lim_.rotaryRapidDegPerMin));
    if (!aOnly) {
      double slowest = 0;  // minutes: every axis moves at once, the slowest one sets the time
      for (int k = 0; k < 3; ++k)
        if (lim_.axisRapid[k] > 0)
          slowest = std::max(slowest, std::abs(m.to[k] - m.from[k]) / lim_.axisRapid[k]);
      if (slowest > 0) rate = std::min(rate, len / slowest);
    }
  } else {
    if (!(m.feed > 0)) {
      throw InputError("feed move without a feed rate (F)", SourceLocation{"", m.line, 0});
    }
    rate = m.feed;
    if (lim_.maxFeed > 0 && !m.inverseTime) rate = std::min(rate, lim_.maxFeed);
  }
  const int tool = m.tool;
  if (tool != tool_) tool_ = tool;

  if (lim_.accel <= 0) {
    addTime(rapid, tool, opIndex, len / rate * 60.0);
    return;
  }

  Segment s;
  s.length = len;
  s.vmax = rate / 60.0;
  if (m.kind == MoveKind::Arc) {
    const double r = arcRadius(m);
    if (r > 0) s.vmax = std::min(s.vmax, std::sqrt(lim_.accel * r));
    s.dirIn = arcTangent(m, 0);
    s.dirOut = arcTangent(m, 1);
  } else if (aOnly) {
    s.dirIn = s.dirOut = Vec3d::Zero();
  } else {
    s.dirIn = s.dirOut = (m.to.head<3>() - m.from.head<3>()) / len;
  }
  s.tool = tool;
  s.op = opIndex;
  s.rapid = rapid;
  // Entry junction limit (grbl): θ the angle between the directions; a reversal or an
  // undefined direction stops, a straight line keeps the lower of the two speeds.
  double vj = 0;
  if (haveLast_ && lastDir_.squaredNorm() > 0 && s.dirIn.squaredNorm() > 0) {
    const double cosTheta = -lastDir_.dot(s.dirIn);  // −1 straight on, +1 reversal
    if (cosTheta < 0.999999) {
      if (cosTheta <= -0.999999) {
        vj = kInf;
      } else {
        const double sinHalf = std::sqrt(0.5 * (1.0 - cosTheta));
        vj = std::sqrt(lim_.accel * lim_.junctionDeviation * sinHalf / (1.0 - sinHalf));
      }
    }
  }
  s.junctionMax = vj;
  s.plannedEntry = 0;
  lastDir_ = s.dirOut;
  haveLast_ = true;
  buf_.push_back(s);
  bufLen_ += s.length;
  maxV_ = std::max(maxV_, s.vmax);
  const double dStop = maxV_ * maxV_ / (2 * lim_.accel);
  if ((bufLen_ >= 2 * dStop && buf_.size() >= 4) || buf_.size() >= kMaxWindow) {
    planBackward();
    size_t n = 0;
    double rest = bufLen_;
    while (n + 1 < buf_.size()) {
      rest -= buf_[n].length;
      if (rest < dStop) break;
      ++n;
    }
    if (buf_.size() >= kMaxWindow) n = std::max(n, buf_.size() / 2);
    commitFront(n);
  }
}

void CycleTimeEstimator::planBackward() {
  const double a = lim_.accel;
  // The last buffered segment ends at rest: exact at the program's end, tool changes and dwells,
  // conservative elsewhere (only segments with enough look-ahead behind them are committed).
  double exitSpeed = 0;
  for (size_t k = buf_.size(); k-- > 0;) {
    Segment& s = buf_[k];
    double entry = std::min(s.junctionMax, s.vmax);
    if (k > 0) entry = std::min(entry, buf_[k - 1].vmax);
    entry = std::min(entry, std::sqrt(exitSpeed * exitSpeed + 2 * a * s.length));
    s.plannedEntry = entry;
    exitSpeed = entry;
  }
}

void CycleTimeEstimator::commitFront(size_t count) {
  const double a = lim_.accel;
  count = std::min(count, buf_.size());
  for (size_t k = 0; k < count; ++k) {
    const Segment& s = buf_[k];
    const double vi = std::min(vExit_, s.plannedEntry);
    const double plannedExit = k + 1 < buf_.size() ? buf_[k + 1].plannedEntry : 0.0;
    const double ve = std::min(plannedExit, std::sqrt(vi * vi + 2 * a * s.length));
    addTime(s.rapid, s.tool, s.op, profileTime(s.length, vi, ve, s.vmax, a));
    vExit_ = ve;
    bufLen_ -= s.length;
  }
  buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(count));
  if (buf_.empty()) bufLen_ = 0;
}

void CycleTimeEstimator::stop() {
  planBackward();
  commitFront(buf_.size());
  vExit_ = 0;
  haveLast_ = false;
}

void CycleTimeEstimator::onToolChange(int line, int tool) {
  stop();
  tool_ = tool;
  op_ = -1;
  const int op = currentOp(line);  // the change is the start of the tool's operation
  t_.toolChange_s += lim_.toolChangeSeconds;
  t_.total_s += lim_.toolChangeSeconds;
  t_.perTool_s[tool] += lim_.toolChangeSeconds;
  t_.operations[size_t(op)].seconds += lim_.toolChangeSeconds;
}

void CycleTimeEstimator::onDwell(int /*line*/, double seconds) {
  stop();
  const double s = std::max(0.0, seconds);
  t_.dwell_s += s;
  t_.total_s += s;
  t_.perTool_s[tool_] += s;
  if (op_ >= 0) t_.operations[size_t(op_)].seconds += s;
}

const CycleTime& CycleTimeEstimator::finish() {
  stop();
  return t_;
}

CycleTime estimateCycleTime(const MoveList& moves, const MachineLimits& limits) {
  CycleTimeEstimator e(limits);
  for (const Move& m : moves) e.onMove(m);
  return e.finish();
}

}  // namespace voxcam::gcode
