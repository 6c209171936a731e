#include "planner/relief/flat_cl.h"

#include <cmath>

#include "core/errors.h"
#include "planner/relief/grid_drop.h"
#include "planner/relief/span_edge.h"

namespace voxcam::relief {

namespace {

// Distance inside the span [lo, hi] of a coordinate (the nearer edge).
double inside(double t, double lo, double hi) { return std::min(t - lo, hi - t); }

// The flat edge floor's worst dip under the straight move from (ta, za) to (tb, zb) along one
// axis of the span [lo, hi] (split where the move crosses the midline, where the distance to the
// nearer edge bends).
double edgeDip(const Cutter& c, double lo, double hi, double ta, double za, double tb, double zb) {
  const double mid = 0.5 * (lo + hi);
  if ((ta - mid) * (tb - mid) < 0) {
    const double zm = za + (zb - za) * (mid - ta) / (tb - ta);
    return std::max(edgeDip(c, lo, hi, ta, za, mid, zm), edgeDip(c, lo, hi, mid, zm, tb, zb));
  }
  return flatEdgeViolation(c, inside(ta, lo, hi), za, inside(tb, lo, hi), zb);
}

}  // namespace

std::vector<double> passPositions(double a, double b, double stepover) {
  if (!(stepover > 0)) throw UsageError("stepover must be positive", "--stepover");
  const int n = std::max(1, int(std::ceil((b - a) / stepover - 1e-9)));
  std::vector<double> out;
  for (int k = 0; k <= n; ++k) out.push_back(a + (b - a) * k / n);
  return out;
}

std::vector<std::vector<Vec3d>> flatClPasses(const FieldGrid& f, const Cutter& cutter,
                                             const PassOptions& o) {
  const GridDrop drop(f, cutter);
  const bool alongU = o.dir == PassDir::U;
  // Pass positions snap to grid rows/columns (the CL points sit on samples).
  std::vector<int> across;
  const double sAcross = alongU ? f.sv : f.sx, s = alongU ? f.sx : f.sv;  // s: step along a pass
  for (double c : alongU ? passPositions(f.v0, f.vEnd(), o.stepover)
                         : passPositions(f.x0, f.xEnd(), o.stepover))
    across.push_back(int(std::lround((c - (alongU ? f.v0 : f.x0)) / sAcross)));
  const int along = alongU ? f.nx : f.nv;
  const float floorZ = f.minZ();
  // The stock beyond the span (span_edge.h): the floor per column and per row, the higher of the
  // two per sample (−h(min(dx, dy)) = max(−h(dx), −h(dy)), h nondecreasing).
  std::vector<double> colFloor(size_t(f.nx)), rowFloor(size_t(f.nv));
  for (int i = 0; i < f.nx; ++i)
    colFloor[size_t(i)] = flatEdgeFloor(cutter, inside(f.x(i), f.x0, f.xEnd()));
  for (int j = 0; j < f.nv; ++j)
    rowFloor[size_t(j)] = flatEdgeFloor(cutter, inside(f.v(j), f.v0, f.vEnd()));
  std::vector<std::vector<Vec3d>> passes(across.size(), std::vector<Vec3d>(size_t(along)));
  // Blocks of a pass, so each thread walks along it and the previous contact cell is a good hint.
  constexpr int kChunk = 256;
  const int chunks = (along + kChunk - 1) / kChunk;
  parallelFor(
      int64_t(across.size()) * chunks,
      [&](int64_t n) {
        if (o.progress && !o.progress->step(0)) return;
        const size_t p = size_t(n / chunks);
        const int k0 = int(n % chunks) * kChunk, k1 = std::min(along, k0 + kChunk);
        int hi = -1, hj = -1;
        for (int k = k0; k < k1; ++k) {
          const int i = alongU ? k : across[p], j = alongU ? across[p] : k;
          const float z = std::max(drop.tipZ(i, j, hi, hj), floorZ);
          const double edge = std::max(colFloor[size_t(i)], rowFloor[size_t(j)]);
          passes[p][size_t(k)] = Vec3d(f.x(i), f.v(j), std::max(double(z), edge));
        }
        if (o.progress) o.progress->step(uint64_t(k1 - k0));
      },
      2);
  if (o.progress) o.progress->check();
  // A straight move between two samples can need more than either end where the CL curve jumps
  // (a steep wall between them): anywhere on it the tool is within one step s of both ends, so the
  // tip height it needs is at most the smaller of the two ends' heights under the profile shrunk by
  // s (GridDrop's shrink). Where the lower end lies below that bound it is raised to it: the move
  // then stays above every grid sample (it leaves at most a step's width at the wall's foot).
  const GridDrop reach(f, cutter, s);
  parallelFor(
      int64_t(passes.size()),
      [&](int64_t p) {
        auto& pass = passes[size_t(p)];
        for (size_t k = 0; k + 1 < pass.size(); ++k) {
          Vec3d& a = pass[k];
          Vec3d& b = pass[k + 1];
          if (std::abs(a.z() - b.z()) <= 0.5 * s) continue;
          auto cell = [&](const Vec3d& q, int& i, int& j) {
            i = int(std::lround((q.x() - f.x0) / f.sx));
            j = int(std::lround((q.y() - f.v0) / f.sv));
          };
          int ia, ja, ib, jb;
          cell(a, ia, ja);
          cell(b, ib, jb);
          const double bound = std::min(reach.tipZ(ia, ja), reach.tipZ(ib, jb));
          Vec3d& low = a.z() < b.z() ? a : b;
          if (low.z() < bound) low.z() = bound;
        }
        // Between two samples the edge floor bends (−h is concave): a straight move can dip under
        // it even with both ends on it (~s²·h″/8, more near a ball's equator). Both ends go up by
        // the dip, so the move stays on or above the floor (the floor across a pass is constant
        // along it).
        for (size_t k = 0; k + 1 < pass.size(); ++k) {
          Vec3d& a = pass[k];
          Vec3d& b = pass[k + 1];
          const double dip = alongU ? edgeDip(cutter, f.x0, f.xEnd(), a.x(), a.z(), b.x(), b.z())
                                    : edgeDip(cutter, f.v0, f.vEnd(), a.y(), a.z(), b.y(), b.z());
          if (dip > 0) {
            a.z() += dip;
            b.z() += dip;
          }
        }
      },
      4);
  return passes;
}

}  // namespace voxcam::relief
