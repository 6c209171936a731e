#include "gcode/arc.h"

#include <cmath>
#include <string>

#include "core/errors.h"

namespace voxcam::gcode {

namespace {

constexpr double kFullCircleEps = 1e-9;  // mm: start == end in the plane -> a full turn
constexpr int kMaxSegments = 10'000'000;

struct PlaneCoords {
  double su, sv, eu, ev, cu, cv;
};

PlaneCoords coords(const Move& a) {
  const PlaneAxes ax = planeAxes(a.plane);
  return {a.from[ax.u], a.from[ax.v], a.to[ax.u], a.to[ax.v], a.center[ax.u], a.center[ax.v]};
}

}  // namespace

PlaneAxes planeAxes(Plane p) {
  switch (p) {
    case Plane::XY:
      return {0, 1, 2};
    case Plane::ZX:
      return {2, 0, 1};
    case Plane::YZ:
      return {1, 2, 0};
  }
  return {0, 1, 2};
}

double arcRadius(const Move& arc) {
  const PlaneCoords c = coords(arc);
  return std::hypot(c.su - c.cu, c.sv - c.cv);
}

double arcSweep(const Move& arc) {
  const PlaneCoords c = coords(arc);
  constexpr double kTwoPi = 2 * kPi;
  const double ts = std::atan2(c.sv - c.cv, c.su - c.cu);
  const double te = std::atan2(c.ev - c.cv, c.eu - c.cu);
  const bool closed = std::hypot(c.eu - c.su, c.ev - c.sv) < kFullCircleEps;
  double d;
  if (closed) {
    d = kTwoPi;
  } else if (!arc.cw) {
    d = te - ts;
    while (d <= 0) d += kTwoPi;
    while (d > kTwoPi) d -= kTwoPi;
  } else {
    d = ts - te;
    while (d <= 0) d += kTwoPi;
    while (d > kTwoPi) d -= kTwoPi;
  }
  d += kTwoPi * std::max(0, arc.turns);
  return arc.cw ? -d : d;
}

double arcLength(const Move& arc) {
  const PlaneCoords c = coords(arc);
  const PlaneAxes ax = planeAxes(arc.plane);
  const double rs = std::hypot(c.su - c.cu, c.sv - c.cv);
  const double re = std::hypot(c.eu - c.cu, c.ev - c.cv);
  const double inPlane = std::abs(arcSweep(arc)) * 0.5 * (rs + re);
  const double dn = arc.to[ax.n] - arc.from[ax.n];
  return std::hypot(inPlane, dn);
}

namespace {

// Shared by arcPointAt and linearizeArc so both give identical points.
struct ArcFrame {
  PlaneAxes ax;
  double cu, cv, ts, sweep, rs, re;
};

ArcFrame frame(const Move& arc) {
  const PlaneCoords c = coords(arc);
  ArcFrame f;
  f.ax = planeAxes(arc.plane);
  f.cu = c.cu;
  f.cv = c.cv;
  f.ts = std::atan2(c.sv - c.cv, c.su - c.cu);
  f.sweep = arcSweep(arc);
  f.rs = std::hypot(c.su - c.cu, c.sv - c.cv);
  f.re = std::hypot(c.eu - c.cu, c.ev - c.cv);
  return f;
}

Vec4d pointAt(const Move& arc, const ArcFrame& f, double t) {
  if (t >= 1.0) return arc.to;
  if (t <= 0.0) return arc.from;
  const double th = f.ts + t * f.sweep;
  const double r = f.rs + t * (f.re - f.rs);
  Vec4d p;
  p[f.ax.u] = f.cu + r * std::cos(th);
  p[f.ax.v] = f.cv + r * std::sin(th);
  p[f.ax.n] = arc.from[f.ax.n] + t * (arc.to[f.ax.n] - arc.from[f.ax.n]);
  p[3] = arc.from[3] + t * (arc.to[3] - arc.from[3]);
  return p;
}

}  // namespace

Vec4d arcPointAt(const Move& arc, double t) { return pointAt(arc, frame(arc), t); }

int arcSegmentCount(const Move& arc, double chordTol) {
  if (!(chordTol > 0)) {
    throw UsageError("arc chord tolerance must be > 0, got " + std::to_string(chordTol));
  }
  const double r = std::max(arcRadius(arc), 0.0);
  const double sweep = std::abs(arcSweep(arc));
  if (r <= 0) return 1;
  const double x = std::clamp(1.0 - chordTol / r, -1.0, 1.0);
  const double maxStep = std::min(2.0 * std::acos(x), 2.0 * kPi / 3.0);
  const double n = std::ceil(sweep / maxStep - 1e-12);
  if (n > kMaxSegments) {
    throw ResourceError("arc of radius " + std::to_string(r) + " mm at chord tolerance " +
                        std::to_string(chordTol) + " mm needs more than 1e7 segments");
  }
  return std::max(1, static_cast<int>(n));
}

std::vector<Vec4d> linearizeArc(const Move& arc, double chordTol) {
  const int n = arcSegmentCount(arc, chordTol);
  const ArcFrame f = frame(arc);
  std::vector<Vec4d> pts;
  pts.reserve(n);
  for (int i = 1; i < n; ++i) pts.push_back(pointAt(arc, f, static_cast<double>(i) / n));
  pts.push_back(arc.to);
  return pts;
}

}  // namespace voxcam::gcode
