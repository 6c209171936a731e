#pragma once
// Element math of the collision check (issue 20), shared by the CPU loop (collision.cpp) and the
// CUDA kernel (removal_cuda.cu): VOXCAM_HD functions on plain structs, no Eigen, no allocation.
//
// The non-cutting parts of a tool (holder and spindle segments) and the parts that should not cut
// (shank, neck; against fixtures every part, the flutes included) are convex solids of revolution
// in the tool frame: cone frustums [z0, z1] × radius r0 → r1. For a voxel of a target grid (the
// stock after the flutes' cut, or a fixture) with the target's signed value sm (mm, > 0 inside,
// decoded from the byte, exact within the ramp ±w, clamped beyond) the *gap* of a part is
//     gap = d − sm,   d = the part's swept distance along the primitive (exact, as removal_impl.h)
// Both are 1-Lipschitz distance fields, so min over voxels of gap is the distance between the
// part's sweep and the target's surface where it is positive (the clearance), and minus the
// penetration depth where it is negative (a collision): exact to the voxel quantisation (w/128)
// plus the voxel's offset from the segment joining the two nearest points, which vanishes for the
// plane and cylinder faces of holders and walls. A gap is recorded only where it is at most the
// horizon H (mm): beyond it nothing is measured, which keeps the work on the voxels near the tool.
// The record per primitive and class is a 64-bit key (ordered float of the gap << 32 | voxel id),
// so the minimum and its place do not depend on the order of evaluation (CPU threads or CUDA blocks
// give the same bits).
//
// Needed stick-out (holder and spindle): a material voxel (sm ≥ 0) at tool-frame height zq above
// the primitive's lowest tip and closest horizontal approach r would clear the holder only if the
// stick-out were at least zq + sm − hLow(r), hLow(r) the lowest height above the nose at which the
// stack is r wide. Taking the lowest tip with the closest approach is exact for vertical and
// horizontal motions and conservative (too long) for oblique ones. Recorded for voxels whose
// holder/spindle gap is within H, so it is exact when it is at least stickout − H.
#include <cstdint>
#include <cstring>

#include "core/hd.h"
#include "simulator/removal_impl.h"

namespace voxcam::simulator::detail {

constexpr int kClsHolder = 0, kClsSpindle = 1, kClsShank = 2, kClsNeck = 3, kClsCutter = 4;
constexpr int kNumCls = 5;
constexpr int kMaxParts = 16;
constexpr unsigned long long kNoGap = ~0ull;  // no gap recorded
constexpr double kVolumeUnit = 1.0 / 1024;    // of a voxel³: the fixed-point volume sums

struct CheckPart {
  double z0, z1, r0, r1;  // tool frame, mm: a frustum from height z0 (radius r0) to z1 (r1)
  int cls;                // kCls*
  int widening;           // r1 >= r0: the vertical sweep has a closed form
};

struct CheckShape {
  int n;  // parts (the cutter's flutes are part kClsCutter via the ToolShape)
  CheckPart part[kMaxParts];
  int cutter;          // 1: the flutes count too (fixtures), evaluated through ToolShape
  double radius;       // largest radius of any checked part, mm
  double zLow, zHigh;  // lowest and highest tool-frame height of the checked parts
  double stickout;     // holder nose above the tip (needed stick-out reference)
  int hasHolder;       // any holder or spindle part
  double cutterRadius, cutterTop;  // the flutes' reach (cutter == 1)
};

// The units of work of a shape: its parts, then the flutes when they count. The brick loops walk
// each unit's own box (a wide holder far above the stock costs nothing where the shank is near).
VOXCAM_HD_INLINE int checkUnits(const CheckShape& s) { return s.n + (s.cutter ? 1 : 0); }

// The shape restricted to unit u for its box (radius, zLow, zHigh).
VOXCAM_HD_INLINE CheckShape unitBox(const CheckShape& s, int u) {
  CheckShape b = s;
  if (u < s.n) {
    b.radius = dmax(s.part[u].r0, s.part[u].r1);
    b.zLow = s.part[u].z0;
    b.zHigh = s.part[u].z1;
  } else {
    b.radius = s.cutterRadius;
    b.zLow = 0;
    b.zHigh = s.cutterTop;
  }
  return b;
}

// Per primitive: per class the smallest gap key, the overlap volume (fixed point, kVolumeUnit
// voxel³) and the needed stick-out key (ordered float, max; 0 = none).
struct CheckResult {
  unsigned long long minKey[kNumCls];
  unsigned long long volume[kNumCls];
  unsigned int needKey;
  unsigned int pad;
};

VOXCAM_HD_INLINE unsigned int orderedFloat(float f) {
  unsigned int u;
  memcpy(&u, &f, 4);
  return (u & 0x80000000u) ? ~u : (u | 0x80000000u);
}

VOXCAM_HD_INLINE float unorderFloat(unsigned int k) {
  const unsigned int u = (k & 0x80000000u) ? (k & 0x7fffffffu) : ~k;
  float f;
  memcpy(&f, &u, 4);
  return f;
}

// Exact 2D signed distance of the frustum [z0, z1 + ext] (the straight top extended by ext, only
// used for widening parts), axis interior.
VOXCAM_HD_INLINE double frustumSdf(const CheckPart& p, double r, double z, double ext) {
  r = fabs(r);
  const double top = p.z1 + ext;
  double d2 = segDist2(r, z, 0, p.z0, p.r0, p.z0);
  d2 = dmin(d2, segDist2(r, z, p.r0, p.z0, p.r1, p.z1));
  if (ext > 0) d2 = dmin(d2, segDist2(r, z, p.r1, p.z1, p.r1, top));
  d2 = dmin(d2, segDist2(r, z, p.r1, top, 0, top));
  const double d = sqrt(d2);
  bool inside = false;
  if (z >= p.z0 && z <= top) {
    const double h = p.z1 - p.z0;
    const double rad = z >= p.z1 || h <= 0 ? p.r1 : p.r0 + (p.r1 - p.r0) * (z - p.z0) / h;
    inside = r <= rad;
  }
  return inside ? -d : d;
}

// Minimum over t in [0, 1] of the frustum's SDF at q − t·D, clamped to [lo, hi] (as sweepPiece).
VOXCAM_HD_INLINE double sweepFrustum(const CheckPart& p, double qx, double qy, double qz, double dx,
                                     double dy, double dz, double lo, double hi, double tol) {
  const double dxy2 = dx * dx + dy * dy;
  const double len = sqrt(dxy2 + dz * dz);
  if (len <= 1e-12) return dclamp(frustumSdf(p, sqrt(qx * qx + qy * qy), qz, 0), lo, hi);
  if (fabs(dz) <= 1e-12 * len) {  // horizontal: closest horizontal approach (convex, revolved)
    double t = (qx * dx + qy * dy) / dxy2;
    t = dclamp(t, 0.0, 1.0);
    const double ex = qx - t * dx, ey = qy - t * dy;
    return dclamp(frustumSdf(p, sqrt(ex * ex + ey * ey), qz, 0), lo, hi);
  }
  if (p.widening && dxy2 <= 1e-24 * len * len) {  // vertical: lowest pose, top extended
    const double zlow = dmin(0.0, dz);
    return dclamp(frustumSdf(p, sqrt(qx * qx + qy * qy), qz - zlow, fabs(dz)), lo, hi);
  }
  return convexMin01<true>(
      [&](double t) {
        const double ex = qx - t * dx, ey = qy - t * dy;
        return frustumSdf(p, sqrt(ex * ex + ey * ey), qz - t * dz, 0);
      },
      len, lo, hi, tol);
}

// Lowest tool-frame height at which the holder/spindle stack is at least r wide (1e30: never).
VOXCAM_HD_INLINE double stackLowAt(const CheckShape& s, double r) {
  double best = 1e30;
  for (int i = 0; i < s.n; ++i) {
    const CheckPart& p = s.part[i];
    if (p.cls != kClsHolder && p.cls != kClsSpindle) continue;
    double z;
    if (p.r0 >= r)
      z = p.z0;
    else if (p.r1 >= r)
      z = p.z0 + (r - p.r0) / (p.r1 - p.r0) * (p.z1 - p.z0);
    else
      continue;
    best = dmin(best, z);
  }
  return best;
}

// The target's signed value (mm, > 0 inside) of a byte.
VOXCAM_HD_INLINE double decodeTarget(uint8_t b, double w) {
  return w * (double(b) - 128.0) / 128.0;
}

// One voxel (workpiece point x, y, z with target value sm, voxel id `vid`) against one primitive:
// updates `out` (plain stores; the caller merges with min / add / max as its threads need). The
// per-class record is returned in gapKey[], volume in vol[], the needed stick-out key in *need.
// `only`: the one unit (checkUnits) to evaluate, or -1 for all.
VOXCAM_HD_INLINE void checkVoxel(const CheckShape& s, const ToolShape& ts, const CutPrimitive& c,
                                 double x, double y, double z, double sm, double H, double voxel,
                                 double tol, unsigned int vid, int only, unsigned long long* gapKey,
                                 unsigned long long* vol, unsigned int* need) {
  for (int k = 0; k < kNumCls; ++k) {
    gapKey[k] = kNoGap;
    vol[k] = 0;
  }
  *need = 0;
  double pm[3];
  toMachine(c.axis, c.ca, c.sa, x, y, z, pm);
  const double qx = pm[0] - c.p0[0], qy = pm[1] - c.p0[1], qz = pm[2] - c.p0[2];
  const double dx = c.p1[0] - c.p0[0], dy = c.p1[1] - c.p0[1], dz = c.p1[2] - c.p0[2];
  const double reach = H + dmax(sm, 0.0);
  const double zlow = dmin(0.0, dz), zhigh = dmax(0.0, dz);
  if (qz - zlow < s.zLow - reach || qz - zhigh > s.zHigh + reach) return;
  double r;
  {
    const double l2 = dx * dx + dy * dy;
    double t = l2 > 0 ? (qx * dx + qy * dy) / l2 : 0.0;
    t = dclamp(t, 0.0, 1.0);
    const double ex = qx - t * dx, ey = qy - t * dy;
    r = sqrt(ex * ex + ey * ey);
  }
  if (r - s.radius >= reach) return;
  const double hi = H + sm + tol;
  double dCls[kNumCls];
  for (int k = 0; k < kNumCls; ++k) dCls[k] = 1e30;
  for (int i = 0; i < s.n; ++i) {
    if (only >= 0 && only != i) continue;
    const CheckPart& p = s.part[i];
    // The part's own reach first (the bounds above are the whole assembly's): a holder far
    // above the stock costs no sweep where only the shank is near.
    if (qz - zlow < p.z0 - reach || qz - zhigh > p.z1 + reach || r - dmax(p.r0, p.r1) >= reach)
      continue;
    const double d = sweepFrustum(p, qx, qy, qz, dx, dy, dz, -1e30, hi, tol);
    dCls[p.cls] = dmin(dCls[p.cls], d);
  }
  if (s.cutter && (only < 0 || only == s.n)) {
    double dc, dsh;
    sweptDistance(ts, c, c.ca, c.sa, x, y, z, -1e30, hi, tol, &dc, &dsh);
    dCls[kClsCutter] = dc;
  }
  const double contact = voxel / 8;
  for (int k = 0; k < kNumCls; ++k) {
    const double gap = dCls[k] - sm;
    if (!(gap <= H)) continue;
    gapKey[k] = (static_cast<unsigned long long>(orderedFloat(float(gap))) << 32) | vid;
    if (gap <= -contact)
      vol[k] = static_cast<unsigned long long>(dmin(-gap / voxel, 1.0) / kVolumeUnit + 0.5);
  }
  if (s.hasHolder && sm >= 0 && dmin(dCls[kClsHolder], dCls[kClsSpindle]) - sm <= H) {
    const double low = stackLowAt(s, r);
    if (low < 1e29) {
      const double needed = (qz - zlow) + sm - (low - s.stickout);
      if (needed > 0) *need = orderedFloat(float(needed));
    }
  }
}

// Bricks of grid g (inclusive ranges) a primitive's checked parts can come within H of, inside the
// target's box [mlo, mhi] with material within radius mr of the rotation axis (as primBricks).
VOXCAM_HD_INLINE BrickRange checkBricks(const StockView& g, const CheckShape& s,
                                        const CutPrimitive& c, const double* mlo, const double* mhi,
                                        double mr, double H) {
  double lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = dmin(c.p0[a], c.p1[a]);
    hi[a] = dmax(c.p0[a], c.p1[a]);
  }
  const double rad = s.radius + H + g.w;
  lo[0] -= rad;
  hi[0] += rad;
  lo[1] -= rad;
  hi[1] += rad;
  lo[2] += s.zLow - H - g.w;
  hi[2] += s.zHigh + H + g.w;
  const double margin = g.w + g.voxel;
  BrickRange br{1, 0, 1, 0, 1, 0};
  double wlo[3], whi[3];
  if (!machineBoxToWorkpiece(c, lo, hi, mr, wlo, whi)) return br;
  const double o[3] = {g.ox, g.oy, g.oz};
  const int n[3] = {g.nx, g.ny, g.nz};
  int b0[3], b1[3];
  for (int a = 0; a < 3; ++a) {
    const double l = dmax(wlo[a], mlo[a]) - margin, h = dmin(whi[a], mhi[a]) + margin;
    if (l > h) return br;
    const double fl = floor((l - o[a]) / g.voxel), fh = ceil((h - o[a]) / g.voxel);
    if (fh < 0 || fl > n[a] - 1) return br;
    b0[a] = int(dclamp(fl, 0.0, double(n[a] - 1))) / kB;
    b1[a] = int(dclamp(fh, 0.0, double(n[a] - 1))) / kB;
  }
  br.i0 = b0[0];
  br.i1 = b1[0];
  br.j0 = b0[1];
  br.j1 = b1[1];
  br.k0 = b0[2];
  br.k1 = b1[2];
  return br;
}

}  // namespace voxcam::simulator::detail
