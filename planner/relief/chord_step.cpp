#include "planner/relief/chord_step.h"

#include <algorithm>
#include <cmath>

#include "core/errors.h"

namespace voxcam::relief {

double chordDeviation(double rho, double theta) { return rho * (1 - std::cos(theta)); }

double chordHalfAngle(const Vec3d& n1, const Vec3d& n2) {
  return 0.5 * std::acos(std::clamp(n1.dot(n2), -1.0, 1.0));
}

double chordStepLength(double rho, double tol) {
  if (!(rho > 0) || !(tol > 0))
    throw InputError("chord step needs a positive radius and tolerance", "--chord-tol");
  if (tol >= rho) return 2 * rho;
  const double theta = std::acos(1 - tol / rho);
  return 2 * rho * std::sin(theta);
}

std::vector<Vec3d> selectChordPoints(const std::vector<Vec3d>& p, int axis, double tol,
                                     int maxRun) {
  const size_t n = p.size();
  if (n <= 2 || !(tol > 0)) return p;
  const double t2 = tol / 2;
  auto t = [&](size_t k) { return p[k][axis]; };
  std::vector<size_t> keep{0};
  size_t a = 0;
  double lo = -kInf, hi = kInf;  // slopes from the anchor that keep every point between within t2
  size_t j = 1;
  while (j < n) {
    const double dt = t(j) - t(a);
    const double m = dt != 0 ? (p[j].z() - p[a].z()) / dt : 0;
    const bool ok = j == a + 1 || (m >= lo && m <= hi && int(j - a) <= maxRun);
    if (ok) {
      if (dt != 0) {
        lo = std::max(lo, (p[j].z() - p[a].z() - t2) / dt);
        hi = std::min(hi, (p[j].z() - p[a].z() + t2) / dt);
      }
      ++j;
    } else {
      a = j - 1;
      keep.push_back(a);
      lo = -kInf;
      hi = kInf;
      j = a + 1;
    }
  }
  if (keep.back() != n - 1) keep.push_back(n - 1);
  // Excess of dropped points above each chord, then lift kept points by the larger excess of
  // their two chords: a chord rises at least by the smaller lift of its ends, which covers it.
  const size_t m = keep.size();
  std::vector<double> excess(m - 1, 0.0), lift(m, 0.0);
  for (size_t s = 0; s + 1 < m; ++s) {
    const size_t i0 = keep[s], i1 = keep[s + 1];
    const double dt = t(i1) - t(i0);
    for (size_t k = i0 + 1; k < i1; ++k) {
      const double f = dt != 0 ? (t(k) - t(i0)) / dt : 0;
      const double chord = p[i0].z() + f * (p[i1].z() - p[i0].z());
      excess[s] = std::max(excess[s], p[k].z() - chord);
    }
  }
  for (size_t s = 0; s < m; ++s) {
    if (s > 0) lift[s] = std::max(lift[s], excess[s - 1]);
    if (s + 1 < m) lift[s] = std::max(lift[s], excess[s]);
  }
  std::vector<Vec3d> out(m);
  for (size_t s = 0; s < m; ++s) {
    out[s] = p[keep[s]];
    out[s].z() += lift[s];
  }
  return out;
}

}  // namespace voxcam::relief
