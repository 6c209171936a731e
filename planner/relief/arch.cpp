#include "planner/relief/arch.h"

#include <cmath>
#include <sstream>

#include "core/errors.h"

namespace voxcam::relief {

ArchSpec parseArch(const std::string& s) {
  if (s.rfind("ellipse:", 0) != 0)
    throw UsageError("unknown arch '" + s + "' (expected ellipse:a,b[,stepDeg])", "--arch");
  std::stringstream ss(s.substr(8));
  std::vector<double> v;
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      size_t used = 0;
      v.push_back(std::stod(item, &used));
      if (used != item.size()) throw 0;
    } catch (...) {
      throw UsageError("bad number '" + item + "' in arch '" + s + "'", "--arch");
    }
  }
  if (v.size() < 2 || v.size() > 3)
    throw UsageError("arch needs a,b[,stepDeg]: '" + s + "'", "--arch");
  ArchSpec a;
  a.a = v[0];
  a.b = v[1];
  if (v.size() == 3) a.stepDeg = v[2];
  if (!(a.a > 0) || !(a.b > 0) || !(a.stepDeg > 0) || a.stepDeg > 10)
    throw UsageError("arch semi-axes must be positive and the step in (0, 10] degrees", "--arch");
  return a;
}

std::vector<Vec2d> ellipsePoints(double a, double b, double d, int n) {
  std::vector<Vec2d> p;
  p.reserve(size_t(n) + 1);
  double x = a, y = 0;
  const double c = std::cos(d), s = std::sin(d);
  p.emplace_back(x, y);
  for (int i = 0; i < n; ++i) {
    const double xn = x * c - (a / b) * y * s;
    const double yn = (b / a) * x * s + y * c;
    x = xn;
    y = yn;
    p.emplace_back(x, y);
  }
  return p;
}

namespace {

// Parameter t ∈ [0, π] of the ellipse point above x (relative to the centre) from eq. 1's points.
double paramAt(const std::vector<Vec2d>& pts, double step, double a, double xr) {
  xr = std::clamp(xr, -a, a);
  // x decreases with t; binary search on the polyline.
  size_t lo = 0, hi = pts.size() - 1;
  while (hi - lo > 1) {
    const size_t mid = (lo + hi) / 2;
    (pts[mid].x() >= xr ? lo : hi) = mid;
  }
  const double x0 = pts[lo].x(), x1 = pts[hi].x();
  const double f = x0 != x1 ? (x0 - xr) / (x0 - x1) : 0;
  return (double(lo) + std::clamp(f, 0.0, 1.0)) * step;
}

}  // namespace

double archHeight(const ArchSpec& arch, double width, double x) {
  const double xr = std::clamp(x - width / 2, -arch.a, arch.a);
  return arch.b * std::sqrt(std::max(0.0, 1 - (xr / arch.a) * (xr / arch.a))) - arch.b;
}

ReliefGrid applyArch(const ReliefGrid& g, const ArchSpec& arch) {
  if (arch.a < g.width / 2 - 1e-9)
    throw UsageError("arch semi-axis a = " + std::to_string(arch.a) +
                         " mm is less than half the width " + std::to_string(g.width / 2),
                     "--arch");
  const double step = arch.stepDeg * kPi / 180;
  const int n = int(std::ceil(kPi / step));
  const std::vector<Vec2d> pts = ellipsePoints(arch.a, arch.b, kPi / n, n);
  // Base point and outward unit normal per column.
  std::vector<Vec2d> base(size_t(g.cols)), normal(size_t(g.cols));
  for (int c = 0; c < g.cols; ++c) {
    const double t = paramAt(pts, kPi / n, arch.a, g.xOf(c) - g.width / 2);
    base[size_t(c)] = Vec2d(g.xOf(c), arch.b * std::sin(t) - arch.b);
    normal[size_t(c)] = Vec2d(arch.b * std::cos(t), arch.a * std::sin(t)).normalized();
  }
  ReliefGrid out = g;
  std::vector<double> xs(size_t(g.cols)), zs(size_t(g.cols));
  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.cols; ++c) {
      const Vec2d p = base[size_t(c)] + double(g.at(c, r)) * normal[size_t(c)];
      xs[size_t(c)] = p.x();
      zs[size_t(c)] = p.y();
    }
    // Upper envelope of the displaced polyline over the regular columns.
    std::vector<double> best(size_t(g.cols), -kInf);
    for (int c = 0; c + 1 < g.cols; ++c) {
      double xa = xs[size_t(c)], xb = xs[size_t(c) + 1], za = zs[size_t(c)], zb = zs[size_t(c) + 1];
      if (xa > xb) {
        std::swap(xa, xb);
        std::swap(za, zb);
      }
      const int c0 = std::max(0, int(std::ceil(xa / g.dx - 0.5))),
                c1 = std::min(g.cols - 1, int(std::floor(xb / g.dx - 0.5)));
      for (int k = c0; k <= c1; ++k) {
        const double x = g.xOf(k);
        const double f = xb > xa ? (x - xa) / (xb - xa) : 0;
        best[size_t(k)] = std::max(best[size_t(k)], za + f * (zb - za));
      }
    }
    for (int c = 0; c < g.cols; ++c) {
      // Columns the displaced polyline does not reach (edges pulled inward) keep the nearest end.
      double v = best[size_t(c)];
      if (!std::isfinite(v)) v = c < g.cols / 2 ? zs.front() : zs.back();
      out.at(c, r) = float(v);
    }
  }
  return out;
}

}  // namespace voxcam::relief
