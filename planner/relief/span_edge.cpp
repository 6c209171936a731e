#include "planner/relief/span_edge.h"

#include <algorithm>
#include <cmath>

#include "core/errors.h"

namespace voxcam::relief {

namespace {

// Largest value of f on [a, b]: a few samples pick the bracket, golden-section search refines it
// (exact to ~1e-12 of b − a for a concave f; the samples guard a mildly non-concave one).
template <class F>
double maximize(const F& f, double a, double b) {
  if (!(b > a)) return f(a);
  constexpr int kSamples = 8;
  double best = -kInf;
  int arg = 0;
  for (int k = 0; k <= kSamples; ++k) {
    const double v = f(a + (b - a) * k / kSamples);
    if (v > best) {
      best = v;
      arg = k;
    }
  }
  double lo = a + (b - a) * std::max(0, arg - 1) / kSamples;
  double hi = a + (b - a) * std::min(kSamples, arg + 1) / kSamples;
  constexpr double kG = 0.6180339887498949;
  double x1 = hi - kG * (hi - lo), x2 = lo + kG * (hi - lo);
  double f1 = f(x1), f2 = f(x2);
  for (int it = 0; it < 48; ++it) {
    if (f1 < f2) {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + kG * (hi - lo);
      f2 = f(x2);
    } else {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - kG * (hi - lo);
      f1 = f(x1);
    }
  }
  return std::max({best, f1, f2});
}

}  // namespace

double flatEdgeFloor(const Cutter& c, double d) {
  if (d > c.radius()) return -kInf;
  return -c.heightAt(std::max(0.0, d));
}

double flatEdgeViolation(const Cutter& c, double da, double za, double db, double zb) {
  // Where d ≤ radius, −h(max(0, d)) is concave along the move (h convex and nondecreasing), so
  // floor − z is too: one search over that stretch.
  const double rc = c.radius();
  if (da > rc && db > rc) return -kInf;
  // The floor is highest at the end nearer the edge: nothing to search when both ends clear it.
  const double fa = flatEdgeFloor(c, da), fb = flatEdgeFloor(c, db);
  if (std::max(fa, fb) <= std::min(za, zb)) return std::max(fa - za, fb - zb);
  double t0 = 0, t1 = 1;
  if (da > rc) t0 = (da - rc) / (da - db);
  if (db > rc) t1 = (rc - da) / (db - da);
  return maximize(
      [&](double t) {
        const double d = std::min(rc, da + (db - da) * t);
        return flatEdgeFloor(c, d) - (za + (zb - za) * t);
      },
      t0, t1);
}

CylinderEdge::CylinderEdge(const Cutter& c, double R) : c_(c), R_(R) {
  if (!(R > 0)) throw InternalError("CylinderEdge needs a positive radius");
  // δ*: the corner ρ = R stays the maximum of ρ cos δ − h(ρ sin δ) while the profile's slope at
  // its lateral distance R sin δ is at most cot δ (beyond it the maximum moves inside the plane)
  // and R sin δ is within the cutter's radius. Both fail from some angle on (h′ nondecreasing).
  const double rc = c.radius();
  const double reach = R > rc ? std::asin(rc / R) : kPi / 2;
  auto cornerWins = [&](double d) {
    const double l = R * std::sin(d);
    if (l > rc) return false;
    const double eps = 1e-7 * std::max(rc, 1e-3);
    if (l < eps) return true;
    const double slope = (c.heightAt(l) - c.heightAt(l - eps)) / eps;
    return slope <= std::cos(d) / std::sin(d);
  };
  double lo = 0, hi = reach;
  if (cornerWins(hi)) {
    lo = hi;
  } else {
    for (int it = 0; it < 60; ++it) {
      const double m = 0.5 * (lo + hi);
      (cornerWins(m) ? lo : hi) = m;
    }
  }
  cornerEnd_ = lo;
}

double CylinderEdge::corner(double d) const {
  d = std::max(0.0, d);
  return R_ * std::cos(d) - c_.heightAt(std::min(c_.radius(), R_ * std::sin(d)));
}

double CylinderEdge::floor(double d) const {
  if (d <= 0) return R_;
  if (d >= kPi / 2) return 0;  // the stock beyond lies behind the tip's plane
  if (d <= cornerEnd_) return corner(d);
  // Inside the plane: g(l) = l·cot δ − h(l) over the lateral distance l = ρ sin δ.
  const double sn = std::sin(d), ct = std::cos(d) / sn;
  const double lmax = std::min(c_.radius(), R_ * sn);
  return maximize([&](double l) { return l * ct - c_.heightAt(l); }, 0.0, lmax);
}

double CylinderEdge::violation(double da, double za, double db, double zb) const {
  // Beyond δ* the floor is convex along the move, so floor − z peaks at an end of that stretch;
  // on the corner stretch it is concave: one search there.
  const double fa = floor(da), fb = floor(db);
  const double worst = std::max(fa - za, fb - zb);
  // The floor decreases with δ: highest at the end nearer the edge.
  if (std::max(fa, fb) <= std::min(za, zb)) return worst;
  const double e = cornerEnd_;
  if (da > e && db > e) return worst;
  double t0 = 0, t1 = 1;
  if (da > e) t0 = (da - e) / (da - db);
  if (db > e) t1 = (e - da) / (db - da);
  return std::max(
      worst, maximize([&](double t) { return corner(da + (db - da) * t) - (za + (zb - za) * t); },
                      t0, t1));
}

}  // namespace voxcam::relief
