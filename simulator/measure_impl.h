#pragma once
// Per-sample evaluation of the measurement (measure.h), shared by the CPU loop (measure.cpp) and
// the CUDA kernel (measure_cuda.cu): VOXCAM_HD functions on plain structs and pointers, no Eigen,
// no allocation. The storage of the per-sample lists (moves gathered from the attribution, kept
// primitives, surface candidates) is a template parameter: growable vectors on the host, fixed
// arrays on the device, which raise `overflow` when full (the host then measures that sample).
//
// What one evaluation does (alongNormal): gather the moves attributed to the voxels around p,
// keep the primitives whose swept body comes within rPrune of p (hierarchical culling, exact by
// 1-Lipschitz bounds), march the exact stock SDF (blank ∩ outside of the kept swept bodies) along
// p + t·n near p and root-find the crossing (Illinois, 1e-9 mm); only when there is none near p,
// the voxel field's crossing says where to look (three re-centred passes). The mesh-dependent
// corrections (gouge depth inside the part, residual within the sample's Voronoi cell) need the
// CGAL part query and stay on the host (measure.cpp).
//
// Bit-for-bit: both backends run these functions with the same operation order (the kernel is
// built without FMA contraction), sort the kept primitives by the same total order (distance,
// index), and the swept distance clamped to [lo, hi] equals the clamp of the unclamped value, so
// the early exits change no result.
#include <cstddef>
#include <cstdint>

#include "core/hd.h"
#include "core/sdf_grid_view.h"
#include "simulator/removal_impl.h"

namespace voxcam::simulator::detail {

constexpr int kMeasureChunk = 16;  // primitives per culling chunk, chunks per group

struct MeasureChunk {
  uint32_t first, count, rep;
  double disp;  // bound on how far the chunk's swept bodies lie from the representative's (mm)
};

// Analytic blank (BLANK box or cylinder about X); kind kBlankOther: a mesh (host only).
constexpr int kBlankBox = 0, kBlankCylinder = 1, kBlankOther = 2;
struct BlankShape {
  int kind = kBlankOther;
  double c[3] = {0, 0, 0}, h[3] = {0, 0, 0};  // box centre and half size
  double x0 = 0, x1 = 0, r = 0;               // cylinder
  VOXCAM_HD_INLINE double operator()(double x, double y, double z) const {
    if (kind == kBlankBox) {
      const double qx = fabs(x - c[0]) - h[0], qy = fabs(y - c[1]) - h[1],
                   qz = fabs(z - c[2]) - h[2];
      const double ox = dmax(qx, 0.0), oy = dmax(qy, 0.0), oz = dmax(qz, 0.0);
      return dmin(dmax(qx, dmax(qy, qz)), 0.0) + sqrt(ox * ox + oy * oy + oz * oz);
    }
    const double dr = sqrt(y * y + z * z) - r;
    const double dx = dmax(x0 - x, x - x1);
    const double ox = dmax(dr, 0.0), oz = dmax(dx, 0.0);
    return dmin(dmax(dr, dx), 0.0) + sqrt(ox * ox + oz * oz);
  }
};

// Everything one evaluation reads (host or device pointers).
struct MeasureView {
  const CutPrimitive* prims;
  const ToolShape* shapes;
  const MeasureChunk* chunks;
  const uint32_t* chunkStart;  // per move, into chunks (nMoves + 1)
  const MeasureChunk* groups;
  const uint32_t* groupStart;  // per move, into groups (nMoves + 1)
  const int32_t* shapeOfMove;  // -1: the move cuts nothing
  uint32_t nMoves;
  const uint32_t* table;     // the stock's brick table
  const uint32_t* movePool;  // attribution, aligned with the byte pool
  int bdx, bdy, bdz;         // bricks
  SdfGridView grid;          // bytes (trilinear voxel reading), dims and origin
  double v, w;               // voxel, ramp half-width (mm)
  double tMax, rGather, rPrune, rClamp, window, sweepTol;
};

struct MeasureResult {
  double deviation;
  uint32_t move;
  uint8_t touched, exact;
};

struct V3 {
  double x, y, z;
};
VOXCAM_HD_INLINE V3 along(const V3& p, double t, const V3& n) {
  return V3{p.x + t * n.x, p.y + t * n.y, p.z + t * n.z};
}
VOXCAM_HD_INLINE double dist3(const V3& a, const V3& b) {
  const double dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
  return sqrt(dx * dx + dy * dy + dz * dz);
}

// Bounded lists on caller-provided storage (the device's: local arrays, or global memory slices
// for samples that need many primitives). A push beyond the capacity raises *overflow (the sample
// then goes to the next tier, finally to the host).
struct SpanMoves {
  uint32_t* m;
  int n, cap;
  bool* overflow;
  VOXCAM_HD_INLINE void clear() { n = 0; }
  VOXCAM_HD_INLINE int size() const { return n; }
  VOXCAM_HD_INLINE uint32_t operator[](int i) const { return m[i]; }
  VOXCAM_HD_INLINE bool contains(uint32_t x) const {
    for (int i = 0; i < n; ++i)
      if (m[i] == x) return true;
    return false;
  }
  VOXCAM_HD_INLINE void push(uint32_t x) {
    if (n < cap)
      m[n++] = x;
    else
      *overflow = true;
  }
};

struct SpanList {  // (distance, index) pairs
  double* d;
  uint32_t* p;
  int n, cap;
  bool* overflow;
  VOXCAM_HD_INLINE void clear() { n = 0; }
  VOXCAM_HD_INLINE int size() const { return n; }
  VOXCAM_HD_INLINE double dAt(int i) const { return d[i]; }
  VOXCAM_HD_INLINE uint32_t pAt(int i) const { return p[i]; }
  VOXCAM_HD_INLINE void push(double dd, uint32_t pp) {
    if (n < cap) {
      d[n] = dd;
      p[n] = pp;
      ++n;
    } else {
      *overflow = true;
    }
  }
  VOXCAM_HD_INLINE bool less(int i, int j) const {
    return d[i] < d[j] || (d[i] == d[j] && p[i] < p[j]);
  }
  VOXCAM_HD_INLINE void swap(int i, int j) {
    const double td = d[i];
    d[i] = d[j];
    d[j] = td;
    const uint32_t tp = p[i];
    p[i] = p[j];
    p[j] = tp;
  }
  VOXCAM_HD_INLINE void siftDown(int i, int end) {
    for (;;) {
      int c = 2 * i + 1;
      if (c >= end) return;
      if (c + 1 < end && less(c, c + 1)) ++c;
      if (!less(i, c)) return;
      swap(i, c);
      i = c;
    }
  }
  // Ascending by (d, p), a total order (indices are distinct): the same permutation std::sort
  // gives the host's pairs. Insertion sort for short lists, heap sort for long ones.
  VOXCAM_HD_INLINE void sort() {
    if (n <= 32) {
      for (int i = 1; i < n; ++i)
        for (int j = i; j > 0 && less(j, j - 1); --j) swap(j, j - 1);
      return;
    }
    for (int i = n / 2 - 1; i >= 0; --i) siftDown(i, n);
    for (int end = n - 1; end > 0; --end) {
      swap(0, end);
      siftDown(0, end);
    }
  }
};

struct SpanScratch {
  bool overflow;
  SpanMoves moves, nearP;
  SpanList kept, ds;
  V3 keptC;
};

// Points a SpanScratch at storage: moves and nearP km entries each, kept and ds kp each.
VOXCAM_HD_INLINE void bindScratch(SpanScratch& s, uint32_t* mv, int km, double* d, uint32_t* p,
                                  int kp) {
  s.overflow = false;
  s.moves = SpanMoves{mv, 0, km, &s.overflow};
  s.nearP = SpanMoves{mv + km, 0, km, &s.overflow};
  s.kept = SpanList{d, p, 0, kp, &s.overflow};
  s.ds = SpanList{d + kp, p + kp, 0, kp, &s.overflow};
  s.keptC = V3{0, 0, 0};
}

// The evaluation. Blank: callable (x, y, z) -> signed distance of the blank. Scratch: lists with
// the interface of SpanScratch (a host version with vectors lives in measure.cpp).
template <class Blank>
struct MeasureEval {
  const MeasureView& g;
  const Blank& blank;

  static constexpr double kBig = 1e30;

  VOXCAM_HD_INLINE double dist(uint32_t pi, const V3& q, double lo, double hi) const {
    const CutPrimitive& c = g.prims[pi];
    double cut, shank;
    return sweptDistance(g.shapes[c.tool], c, c.ca, c.sa, q.x, q.y, q.z, lo, hi, g.sweepTol, &cut,
                         &shank);
  }

  VOXCAM_HD_INLINE double voxelDist(const V3& q) const {
    return (128.0 - double(g.grid.sample(q.x, q.y, q.z))) * g.w / 128.0;
  }

  // Where the voxel field puts the crossing along p + t·n (t in mm): march from p in the
  // direction that leaves its side (outwards from material, inwards from air) in steps no longer
  // than the clamped distance allows, then bisect the sign change.
  VOXCAM_HD double voxelBracket(const V3& p, const V3& n) const {
    const double d0 = voxelDist(p);
    const double dir = d0 < 0 ? 1.0 : -1.0;
    if (d0 == 0) return 0;
    double t = 0, d = d0;
    while (fabs(t) < g.tMax) {
      const double step = dmax(0.8 * fabs(d), 0.25 * g.v);
      const double t1 = t + dir * step, d1 = voxelDist(along(p, t1, n));
      if ((d1 >= 0) == (d0 < 0)) {
        double a = t, b = t1, da = d;
        for (int it = 0; it < 12; ++it) {
          const double mid = 0.5 * (a + b), dm = voxelDist(along(p, mid, n));
          if ((dm >= 0) == (da >= 0)) {
            a = mid;
            da = dm;
          } else {
            b = mid;
          }
        }
        return 0.5 * (a + b);
      }
      t = t1;
      d = d1;
    }
    return t;
  }

  // Moves attributed to the voxels of the box within r of c (insertion order, no duplicates).
  template <class Moves>
  VOXCAM_HD void gatherMoves(const V3& c, double r, Moves& out) const {
    out.clear();
    const double v = g.v;
    const double lx = (c.x - g.grid.ox) / v - r / v, hx = (c.x - g.grid.ox) / v + r / v;
    const double ly = (c.y - g.grid.oy) / v - r / v, hy = (c.y - g.grid.oy) / v + r / v;
    const double lz = (c.z - g.grid.oz) / v - r / v, hz = (c.z - g.grid.oz) / v + r / v;
    const int i0 = int(dmax(0.0, floor(lx))), i1 = int(dmin(double(g.grid.nx - 1), ceil(hx)));
    const int j0 = int(dmax(0.0, floor(ly))), j1 = int(dmin(double(g.grid.ny - 1), ceil(hy)));
    const int k0 = int(dmax(0.0, floor(lz))), k1 = int(dmin(double(g.grid.nz - 1), ceil(hz)));
    constexpr int B = kB;
    for (int k = k0; k <= k1; ++k)
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1;) {
          const int bi = i / B;
          const int iEnd = i1 < bi * B + B - 1 ? i1 : bi * B + B - 1;
          const uint32_t t = g.table[size_t(bi + g.bdx * (j / B + g.bdy * (k / B)))];
          if (t >= 2) {
            const uint32_t* row =
                g.movePool + size_t(t - 2) * B * B * B + B * ((j % B) + B * (k % B));
            for (int ii = i; ii <= iEnd; ++ii) {
              const uint32_t m = row[ii % B];
              if (m == kNoMove || m >= g.nMoves) continue;
              if (!out.contains(m)) out.push(m);
            }
          }
          i = iEnd + 1;
        }
  }

  // Primitives of `ms` whose swept body comes within r of c, ascending by their distance at c
  // (exact culling: the swept distance is 1-Lipschitz).
  template <class Moves, class List>
  VOXCAM_HD void prune(const V3& c, const Moves& ms, double r, List& out, V3& keptC) const {
    out.clear();
    keptC = c;
    const double v = g.v;
    for (int mi = 0; mi < ms.size(); ++mi) {
      const uint32_t m = ms[mi];
      if (g.shapeOfMove[m] < 0) continue;
      for (uint32_t gi = g.groupStart[m]; gi < g.groupStart[m + 1]; ++gi) {
        const MeasureChunk& gr = g.groups[gi];
        if (gr.count > 1) {
          const double dr = dist(gr.rep, c, -kBig, r + gr.disp + v);
          if (dr - gr.disp > r) continue;
        }
        for (uint32_t ci = gr.first; ci < gr.first + gr.count; ++ci) {
          const MeasureChunk& ch = g.chunks[ci];
          if (ch.count > 1) {
            const double dr = dist(ch.rep, c, -kBig, r + ch.disp + v);
            if (dr - ch.disp > r) continue;
          }
          for (uint32_t k = 0; k < ch.count; ++k) {
            const uint32_t pi = ch.first + k;
            const double d = dist(pi, c, -kBig, r + v);
            if (d <= r) out.push(d, pi);
          }
        }
      }
    }
    out.sort();
  }

  // Signed distance of the stock (< 0 material) from the blank and the kept primitives, the tool
  // distances clamped to ±clamp. Sorted by the distance at c, a primitive with D(c) − |q − c| ≥
  // the best so far cannot be closer at q (1-Lipschitz), so the loop stops there.
  template <class List>
  VOXCAM_HD double stockSdf(const V3& q, const List& k, const V3& kc, double clamp) const {
    double best = clamp;
    const double rho = dist3(q, kc);
    for (int i = 0; i < k.size(); ++i) {
      if (k.dAt(i) - rho >= best) break;
      best = dmin(best, dist(k.pAt(i), q, -clamp, best));
      if (best <= -clamp) break;
    }
    return dmax(blank(q.x, q.y, q.z), -best);
  }

  // Root of f on [a, b] with f(a) <= 0 <= f(b) (Illinois).
  template <class F>
  VOXCAM_HD static double root(const F& f, double a, double b, double fa, double fb) {
    int side = 0;
    for (int it = 0; it < 100; ++it) {
      if (b - a < 1e-9) break;
      double c = fb != fa ? b - fb * (b - a) / (fb - fa) : 0.5 * (a + b);
      if (!(c > a && c < b) || it % 10 == 9) c = 0.5 * (a + b);
      const double fc = f(c);
      if (fc == 0) return c;
      if (fc > 0) {
        b = c;
        fb = fc;
        if (side == 1) fa *= 0.5;
        side = 1;
      } else {
        a = c;
        fa = fc;
        if (side == -1) fb *= 0.5;
        side = -1;
      }
    }
    return fb != fa ? dclamp(a - fa * (b - a) / (fb - fa), a, b) : 0.5 * (a + b);
  }

  // The cutting move (the earliest within 1e-6 mm of the closest: the one that first cut the
  // final surface) and whether a tool forms the surface at q.
  template <class List>
  VOXCAM_HD void surfaceAt(const V3& q, const List& k, const V3& kc, List& ds,
                           MeasureResult& out) const {
    ds.clear();
    const double rho = dist3(q, kc);
    double best = kBig;
    for (int i = 0; i < k.size(); ++i) {
      if (k.dAt(i) - rho > best + 1e-6) break;
      const double d = dist(k.pAt(i), q, -g.rClamp, g.rClamp);
      best = dmin(best, d);
      ds.push(d, g.prims[k.pAt(i)].move);
    }
    uint32_t mv = kNoMove;
    for (int i = 0; i < ds.size(); ++i)
      if (ds.dAt(i) <= best + 1e-6 && ds.pAt(i) < mv) mv = ds.pAt(i);
    out.move = mv;
    out.touched = mv != kNoMove && best <= 1e-5 + 1e-4 * g.v;
  }

  // The crossing near p first: the exact stock SDF at p says material or air (f0 <= 0: material),
  // then the first exit outwards / first material inwards within one voxel.
  template <class S>
  VOXCAM_HD bool localCrossing(const V3& p, const V3& n, S& s, MeasureResult& out,
                               double& f0) const {
    gatherMoves(p, g.rGather, s.moves);
    prune(p, s.moves, g.rPrune, s.kept, s.keptC);
    if (s.overflow) return false;
    auto f = [&](double t) { return stockSdf(along(p, t, n), s.kept, s.keptC, g.rClamp); };
    f0 = f(0);
    const double step = 0.25 * g.v, lim = 1.0 * g.v;  // the gathered voxels cover 1.5 v
    double t = 0, ft = f0;
    const double dir = f0 <= 0 ? 1.0 : -1.0;
    while (fabs(t) < lim) {
      const double t1 = t + dir * step, f1 = f(t1);
      if (dir > 0 ? f1 >= 0 : f1 <= 0) {
        out.deviation = dir > 0 ? root(f, t, t1, ft, f1) : root(f, t1, t, f1, ft);
        surfaceAt(along(p, out.deviation, n), s.kept, s.keptC, s.ds, out);
        return true;
      }
      t = t1;
      ft = f1;
    }
    return false;
  }

  // Along-normal deviation at p (outward unit normal n), before the host's mesh corrections.
  // With s.overflow set on return the result is void (a list was full).
  template <class S>
  VOXCAM_HD MeasureResult alongNormal(const V3& p, const V3& n, S& s) const {
    MeasureResult out{0, kNoMove, 0, 1};
    double f0 = 0;
    if (localCrossing(p, n, s, out, f0)) return out;
    if (s.overflow) return out;
    double tv = voxelBracket(p, n);
    gatherMoves(p, g.rGather, s.nearP);
    for (int pass = 0; pass < 3; ++pass) {
      const V3 c = along(p, tv, n);
      gatherMoves(c, g.rGather, s.moves);
      // The moves around p too (a crossing in a brick that holds no cut voxel has no attribution
      // of its own); more moves only make the stock SDF more exact.
      for (int i = 0; i < s.nearP.size(); ++i)
        if (!s.moves.contains(s.nearP[i])) s.moves.push(s.nearP[i]);
      prune(c, s.moves, g.rPrune, s.kept, s.keptC);
      if (s.overflow) return out;
      auto f = [&](double t) { return stockSdf(along(p, t, n), s.kept, s.keptC, g.rClamp); };
      double ta = tv - 1.5 * g.v, tb = tv + 1.5 * g.v;
      double fa = f(ta), fb = f(tb);
      while (fa > 0 && ta > tv - g.window) {
        ta = dmax(tv - g.window, ta - 0.5 * g.v);
        fa = f(ta);
      }
      while (fb < 0 && tb < tv + g.window) {
        tb = dmin(tv + g.window, tb + 0.5 * g.v);
        fb = f(tb);
      }
      if (fa <= 0 && fb >= 0) {
        const double t = root(f, ta, tb, fa, fb);
        if (fabs(t - tv) <= 1.0 * g.v || pass == 2) {
          out.deviation = t;
          surfaceAt(along(p, t, n), s.kept, s.keptC, s.ds, out);
          return out;
        }
        tv = t;  // re-centre the gathered neighbourhood on the crossing
      } else {
        if (pass == 2) break;
        tv = fa > 0 ? ta - g.v : tb + g.v;
      }
    }
    out.deviation = voxelBracket(p, n);
    // Material at p itself (the exact stock there, f0 <= 0) is stock left on the part, never a
    // cut into it: a bracket reading a gouge started on another crossing (a blank face a few
    // hundredths beside a wall sample, the stock beyond thicker than the window) and read a
    // depth as deep as the part (27 µm "gouges" at the steps relief's end walls, 26 mm raw).
    // The one voxel searched outwards from p found no exit: at least that much is left.
    if (f0 <= 0 && out.deviation < 0) out.deviation = 1.0 * g.v;
    out.exact = 0;
    return out;
  }
};

}  // namespace voxcam::simulator::detail
