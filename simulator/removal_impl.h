#pragma once
// Element math of material removal, shared by the CPU loop (removal_cpu.cpp) and the CUDA kernel
// (removal_cuda.cu): VOXCAM_HD functions on plain structs, no Eigen, no allocation.
//
// The cut is CSG subtraction on the byte field: new = min(old, encodeCut(d)), d the signed
// distance (mm, < 0 inside) from the voxel centre to the volume swept by the whole tool body in
// one CutPrimitive, encodeCut(d) = clamp(round(128 + 128·d/w)) (the stock's byte of -d).
//
// Tool body = two convex solids of revolution about the tool axis (tool frame: tip at the origin,
// axis +z): the cutting body (the generalized cutter's profile, then the straight flutes up to the
// flute length) and the shank cylinder above it. The two overlap by a few ramp widths so that the
// min of their SDFs is the exact SDF of the union inside the ramp (no false "inner face").
//
// Swept distance of one piece along a straight tip motion q(t) = t·D, t in [0, 1] (tool axis
// fixed):
//   * horizontal motion (D.z = 0): exact closed form. At fixed height a convex body symmetric about
//     its axis has an SDF non-decreasing in r, so the minimum over t is taken at the smallest
//     horizontal distance from the point to the tip segment.
//   * vertical motion (D.xy = 0): exact closed form. The profile only widens upwards, so the swept
//     solid is the body at its lowest pose with its straight top extended by |D.z|.
//   * any other direction: the SDF of a convex body is a convex function of the point, so
//     d(t) = sdf(p - t·D) is convex in t; a golden-section search brackets the minimiser until
//     |D|·bracket <= tol (d is |D|-Lipschitz in t), i.e. the minimum is exact to `tol` (0.005
//     voxel), not sampled.
// Simultaneous A (or B) rotation is split on the host (removal.cpp) into sub-steps whose angular
// step keeps the pose error below 0.05 voxel; each sub-step is a straight motion in a frame rotated
// about X (A) or Y (B).
#include <cmath>
#include <cstdint>

#include "core/hd.h"

namespace voxcam::simulator::detail {

constexpr uint32_t kNoMove = 0xffffffffu;
constexpr uint32_t kTagOutside = 0;  // same tags as SdfGridView (core/sdf_grid_view.h)
constexpr uint32_t kTagInside = 1;
constexpr int kB = 8;                // brick edge in voxels (kSdfBrick)
constexpr int kBV = kB * kB * kB;

// Finding flags, per primitive.
constexpr uint32_t kFlagChanged = 1u;  // removed at least kFindingBytes somewhere
constexpr uint32_t kFlagShank = 2u;    // the shank alone removed at least kFindingBytes somewhere
constexpr int kFindingBytes = 8;       // 1/8 voxel at the default ramp of 4 voxels

// Stock::compact's class of an allocated brick, one byte per table entry (the CUDA backend
// classifies on the device and frees by these bytes on the host, removal.cpp).
constexpr uint8_t kVerdictKeep = 0;
constexpr uint8_t kVerdictOutside = 1;  // every voxel 0: freed as outside
constexpr uint8_t kVerdictInside = 2;   // every voxel 255 and never cut: freed as inside

// Geometry of one tool in its own frame (mm), built on the host from a Cutter (removal.cpp).
struct ToolShape {
  double p1r, p1z;            // end of the bottom cone = start of the torus
  double rc, zc, r2;          // torus tube centre and radius
  double sb1, cb1, sb2, cb2;  // sin/cos of beta1 (from horizontal) and beta2 (from vertical)
  double p2r, p2z;            // end of the torus
  double p3r, p3z;            // end of the upper cone = top of the cutting profile
  double cutTop;              // top of the cutting body (flute length, maybe extended into the shank)
  double shankR;              // 0 = no shank
  double shankBottom, shankTop;
  double radius;              // largest radius of the body (cutting or shank)
  double fluteTop;            // flute length as given (findings)
  int ball;                   // pure ball end (R1 = 0, beta = 0, L = 0): 1 capsule + flank,
                              // 2 (shank at least as wide) the exact "vertical capsule" sweep
  double neckR;               // 0 = no neck: a cylinder [neckBottom, neckTop] between the
  double neckBottom, neckTop;  // flutes and the shank (core/cutter.h ToolAssembly)
};

// Lowest tool-frame height of the shank or the neck (1e300: neither).
VOXCAM_HD_INLINE double shankOrNeckBottom(const ToolShape& s) {
  double b = s.shankR > 0 ? s.shankBottom : 1e300;
  if (s.neckR > 0 && s.neckBottom < b) b = s.neckBottom;
  return b;
}

// One straight motion of one tool: tip from p0 to p1 in the frame rotated by `a` (rad) about X
// (axis 0: the A axis) or Y (axis 1: B), i.e. a workpiece point P is looked up at R_x(-a)·P or
// R_y(-a)·P (toMachine). a = 0 for 3-axis moves, where the axis makes no difference.
struct CutPrimitive {
  double p0[3];
  double p1[3];
  double a;
  double ca, sa;  // cos a, sin a, computed once on the host so both backends use the same bits
  uint32_t move;  // index into the simulation's move list (attribution)
  uint32_t tool;  // index into the tool shape table
  uint32_t axis;  // 0: about X (A), 1: about Y (B)
};

// Machine-frame coordinates (the tool's frame: axis +z) of workpiece point (x, y, z) under a
// rotation of angle a (ca = cos a, sa = sin a) about X (axis 0) or Y (axis 1): R(-a)·P. B is A
// with the axes taken cyclically (X→Y, Y→Z, Z→X), so both follow the right-hand rule about their
// axis. At a = 0 (ca = 1, sa = 0) the point comes back bit for bit.
VOXCAM_HD_INLINE void toMachine(uint32_t axis, double ca, double sa, double x, double y, double z,
                                double* p) {
  if (axis == 0) {
    p[0] = x;
    p[1] = ca * y + sa * z;
    p[2] = -sa * y + ca * z;
  } else {
    p[0] = -sa * z + ca * x;
    p[1] = y;
    p[2] = ca * z + sa * x;
  }
}

// The inverse: workpiece coordinates of machine-frame point (x, y, z), R(a)·P.
VOXCAM_HD_INLINE void toWorkpiece(uint32_t axis, double ca, double sa, double x, double y, double z,
                                  double* p) {
  if (axis == 0) {
    p[0] = x;
    p[1] = ca * y - sa * z;
    p[2] = sa * y + ca * z;
  } else {
    p[0] = sa * z + ca * x;
    p[1] = y;
    p[2] = ca * z - sa * x;
  }
}

// Mutable view of the stock's brick layout (same as SdfGridView) plus the attribution pool.
struct StockView {
  uint32_t* table;
  uint8_t* pool;
  uint32_t* moves;  // aligned with pool: the move that last lowered each voxel, kNoMove if none
  int nx, ny, nz;
  int bx, by, bz;
  double ox, oy, oz;
  double voxel;
  double w;  // ramp half-width, mm
};

// Tolerances of the golden-section search (mm) for voxels and for the brick / sub-block tests.
VOXCAM_HD_INLINE double voxelTolerance(double voxel) { return 0.005 * voxel; }
VOXCAM_HD_INLINE double brickTolerance(double voxel) { return 0.05 * voxel; }

VOXCAM_HD_INLINE double dmin(double a, double b) { return a < b ? a : b; }
VOXCAM_HD_INLINE double dmax(double a, double b) { return a > b ? a : b; }
VOXCAM_HD_INLINE double dclamp(double x, double lo, double hi) { return dmin(dmax(x, lo), hi); }

// Stock byte of the cut: the byte of signed distance -d (d = distance to the tool sweep).
VOXCAM_HD_INLINE uint8_t encodeCut(double d, double w) {
  const double v = floor(128.0 + 128.0 * d / w + 0.5);
  return uint8_t(dclamp(v, 0.0, 255.0));
}

VOXCAM_HD_INLINE double segDist2(double px, double pz, double ax, double az, double bx,
                                 double bz) {
  const double dx = bx - ax, dz = bz - az;
  const double l2 = dx * dx + dz * dz;
  double t = l2 > 0 ? ((px - ax) * dx + (pz - az) * dz) / l2 : 0.0;
  t = dclamp(t, 0.0, 1.0);
  const double ex = px - ax - t * dx, ez = pz - az - t * dz;
  return ex * ex + ez * ez;
}

// Radius of the cutting body at height z (0 <= z <= top).
VOXCAM_HD_INLINE double profileRadius(const ToolShape& s, double z) {
  if (z < s.p1z) return s.p1z > 0 ? s.p1r * z / s.p1z : s.p1r;
  if (z < s.p2z) {
    const double c = (s.zc - z) / s.r2;
    return s.rc + s.r2 * sqrt(dmax(0.0, 1.0 - c * c));
  }
  if (z < s.p3z) {
    const double h = s.p3z - s.p2z;
    return h > 0 ? s.p2r + (s.p3r - s.p2r) * (z - s.p2z) / h : s.p3r;
  }
  return s.p3r;
}

// Exact 2D signed distance (r, z) of the cutting body whose straight top ends at `top`.
VOXCAM_HD_INLINE double cutBodySdf(const ToolShape& s, double r, double z, double top) {
  r = fabs(r);
  double d2 = segDist2(r, z, 0, 0, s.p1r, s.p1z);
  if (s.r2 > 0) {
    const double vr = r - s.rc, vz = z - s.zc;
    const bool inSector = (s.sb1 * vz + s.cb1 * vr >= 0) && (vr * s.sb2 + vz * s.cb2 <= 0);
    if (inSector) {
      const double e = sqrt(vr * vr + vz * vz) - s.r2;
      d2 = dmin(d2, e * e);
    }
  }
  d2 = dmin(d2, segDist2(r, z, s.p2r, s.p2z, s.p3r, s.p3z));
  d2 = dmin(d2, segDist2(r, z, s.p3r, s.p3z, s.p3r, top));
  d2 = dmin(d2, segDist2(r, z, s.p3r, top, 0, top));
  const double d = sqrt(d2);
  const bool inside = z >= 0 && z <= top && r <= profileRadius(s, z);
  return inside ? -d : d;
}

// Exact 2D signed distance of the shank cylinder [0, R] x [bottom, top].
VOXCAM_HD_INLINE double shankSdf(const ToolShape& s, double r, double z, double bottom,
                                 double top) {
  if (s.shankR <= 0) return 1e30;
  const double dx = fabs(r) - s.shankR;
  const double dz = dmax(bottom - z, z - top);
  const double ox = dmax(dx, 0.0), oz = dmax(dz, 0.0);
  return dmin(dmax(dx, dz), 0.0) + sqrt(ox * ox + oz * oz);
}

// Exact 2D signed distance of the cylinder [0, R] x [bottom, top].
VOXCAM_HD_INLINE double cylinderSdf(double R, double r, double z, double bottom, double top) {
  const double dx = fabs(r) - R;
  const double dz = dmax(bottom - z, z - top);
  const double ox = dmax(dx, 0.0), oz = dmax(dz, 0.0);
  return dmin(dmax(dx, dz), 0.0) + sqrt(ox * ox + oz * oz);
}

// piece 0 = cutting body, 1 = shank, 2 = a ball's straight flank above its centre, 3 = the neck;
// `ext` extends the top (vertical sweeps).
VOXCAM_HD_INLINE double pieceSdf(const ToolShape& s, int piece, double r, double z, double ext) {
  if (piece == 0) return cutBodySdf(s, r, z, s.cutTop + ext);
  if (piece == 1) return shankSdf(s, r, z, s.shankBottom, s.shankTop + ext);
  if (piece == 3) return cylinderSdf(s.neckR, r, z, s.neckBottom, s.neckTop + ext);
  return cylinderSdf(s.r2, r, z, s.r2, s.cutTop + ext);
}

// Minimum over t in [0, 1] of a convex f(t) that is len-Lipschitz (mm per unit of t), clamped
// to [lo, hi]: a golden-section search brackets the minimiser until len·bracket <= tol, so the
// minimum is exact to tol, not sampled. Returns lo as soon as a value reaches it, hi as soon as
// the Lipschitz bound shows that nothing can get below it. kSeedInterior: whether the first two
// interior samples count towards the minimum (the collision check's frustums do; the removal's
// pieces never did, and their stock bytes stay as they were).
template <bool kSeedInterior, typename F>
VOXCAM_HD_INLINE double convexMin01(const F& f, double len, double lo, double hi, double tol) {
  const double f0 = f(0.0);
  const double f1 = f(1.0);
  double best = dmin(f0, f1);
  if (best <= lo) return lo;
  if (0.5 * (f0 + f1 - len) >= hi) return hi;  // Lipschitz lower bound over the whole segment
  const double g = 0.6180339887498949;
  double a = 0, b = 1;
  double c = b - g * (b - a), d = a + g * (b - a);
  double fc = f(c), fd = f(d);
  if (kSeedInterior) best = dmin(best, dmin(fc, fd));
  while ((b - a) * len > tol) {
    if (fc < fd) {
      b = d;
      d = c;
      fd = fc;
      c = b - g * (b - a);
      fc = f(c);
      best = dmin(best, fc);
    } else {
      a = c;
      c = d;
      fc = fd;
      d = a + g * (b - a);
      fd = f(d);
      best = dmin(best, fd);
    }
    if (best <= lo) return lo;
    // Convexity: the minimum over [a, b] is at least the tangent bound through the two interior
    // samples; if even the Lipschitz bound over the bracket is above hi, stop.
    if (dmin(fc, fd) - (b - a) * len >= hi) return hi;
  }
  return dclamp(best, lo, hi);
}

// Minimum over t in [0, 1] of the piece's SDF at q - t·D (tool frame offsets, mm), clamped to
// [lo, hi]: returns lo as soon as a pose reaches it, hi when no pose can get below it.
VOXCAM_HD_INLINE double sweepPiece(const ToolShape& s, int piece, double qx, double qy,
                                   double qz, double dx, double dy, double dz, double lo,
                                   double hi, double tol) {
  const double dxy2 = dx * dx + dy * dy;
  const double len = sqrt(dxy2 + dz * dz);
  if (len <= 1e-12) return dclamp(pieceSdf(s, piece, sqrt(qx * qx + qy * qy), qz, 0), lo, hi);
  if (fabs(dz) <= 1e-12 * len) {  // horizontal: closest horizontal approach, exact
    double t = (qx * dx + qy * dy) / dxy2;
    t = dclamp(t, 0.0, 1.0);
    const double ex = qx - t * dx, ey = qy - t * dy;
    return dclamp(pieceSdf(s, piece, sqrt(ex * ex + ey * ey), qz, 0), lo, hi);
  }
  if (dxy2 <= 1e-24 * len * len) {  // vertical: lowest pose, top extended, exact
    const double zlow = dmin(0.0, dz);
    return dclamp(pieceSdf(s, piece, sqrt(qx * qx + qy * qy), qz - zlow, fabs(dz)), lo, hi);
  }
  // General direction: convex in t, golden section.
  return convexMin01<false>(
      [&](double t) {
        const double ex = qx - t * dx, ey = qy - t * dy;
        return pieceSdf(s, piece, sqrt(ex * ex + ey * ey), qz - t * dz, 0);
      },
      len, lo, hi, tol);
}

// Swept distance of both pieces at workpiece point (x, y, z), clamped to [lo, hi]; (ca, sa) =
// cos/sin of the primitive's angle a: the point is looked up at toMachine(c.axis, ca, sa, ·).
VOXCAM_HD_INLINE double sweptDistance(const ToolShape& s, const CutPrimitive& c, double ca,
                                      double sa, double x, double y, double z, double lo,
                                      double hi, double tol, double* cutOnly,
                                      double* shankOnly) {
  double p[3];
  toMachine(c.axis, ca, sa, x, y, z, p);
  const double qx = p[0] - c.p0[0], qy = p[1] - c.p0[1], qz = p[2] - c.p0[2];
  const double dx = c.p1[0] - c.p0[0], dy = c.p1[1] - c.p0[1], dz = c.p1[2] - c.p0[2];
  // Cheap rejections: below the lowest tip, or farther than the body radius horizontally.
  const double zlow = dmin(0.0, dz);
  *cutOnly = hi;
  *shankOnly = hi;
  if (qz - zlow <= -hi) return hi;
  {
    const double l2 = dx * dx + dy * dy;
    double t = l2 > 0 ? (qx * dx + qy * dy) / l2 : 0.0;
    t = dclamp(t, 0.0, 1.0);
    const double ex = qx - t * dx, ey = qy - t * dy;
    if (sqrt(ex * ex + ey * ey) - s.radius >= hi) return hi;
  }
  double dCut;
  if (s.ball == 2) {
    // Ball end with the flank up to cutTop inside a shank at least as wide: the body is the set of
    // points within R of the vertical segment from the centre to cutTop (its rounded top lies in
    // the shank), so the swept body is within R of the parallelogram that segment sweeps: exact
    // for any direction, no search.
    const double R = s.r2, h = s.cutTop - R;
    const double rx = qx, ry = qy, rz = qz - R;  // relative to the start centre
    const double uz = h;                         // u = (0, 0, h), v = D
    const double uu = uz * uz, uv = uz * dz, vv = dx * dx + dy * dy + dz * dz;
    const double qu = rz * uz, qv = rx * dx + ry * dy + rz * dz;
    const double det = uu * vv - uv * uv;
    double best = 1e300;
    bool inside = false;
    if (rz <= dmin(0.0, dz)) {
      // Below the lowest centre the nearest point is on the bottom edge: the capsule.
      double t = vv > 0 ? qv / vv : 0.0;
      t = dclamp(t, 0.0, 1.0);
      const double ex = rx - t * dx, ey = ry - t * dy, ez = rz - t * dz;
      best = ex * ex + ey * ey + ez * ez;
      inside = true;
    } else if (det > 1e-12 * uu * vv) {
      const double sP = (qu * vv - qv * uv) / det, tP = (qv * uu - qu * uv) / det;
      if (sP >= 0 && sP <= 1 && tP >= 0 && tP <= 1) {
        const double ex = rx - tP * dx, ey = ry - tP * dy, ez = rz - sP * uz - tP * dz;
        best = ex * ex + ey * ey + ez * ez;
        inside = true;
      }
    }
    if (!inside) {
      auto seg = [&](double ax, double ay, double az, double bx, double by, double bz) {
        const double ux = bx - ax, uy = by - ay, uw = bz - az;
        const double l2 = ux * ux + uy * uy + uw * uw;
        double t = l2 > 0 ? ((rx - ax) * ux + (ry - ay) * uy + (rz - az) * uw) / l2 : 0.0;
        t = dclamp(t, 0.0, 1.0);
        const double ex = rx - ax - t * ux, ey = ry - ay - t * uy, ez = rz - az - t * uw;
        return ex * ex + ey * ey + ez * ez;
      };
      best = dmin(seg(0, 0, 0, 0, 0, uz), seg(dx, dy, dz, dx, dy, dz + uz));
      best = dmin(best, seg(0, 0, 0, dx, dy, dz));
      best = dmin(best, seg(0, 0, uz, dx, dy, dz + uz));
    }
    dCut = dclamp(sqrt(best) - R, lo, hi);
  } else if (s.ball) {
    // Ball end = sphere (centre R above the tip) ∪ straight flank above the centre. The sphere's
    // sweep is the capsule around the centre segment (exact, any direction); the flank only
    // matters for points above the lowest centre.
    const double R = s.r2;
    const double l2 = dx * dx + dy * dy + dz * dz;
    double t = l2 > 0 ? (qx * dx + qy * dy + (qz - R) * dz) / l2 : 0.0;
    t = dclamp(t, 0.0, 1.0);
    const double ex = qx - t * dx, ey = qy - t * dy, ez = qz - R - t * dz;
    dCut = dclamp(sqrt(ex * ex + ey * ey + ez * ez) - R, lo, hi);
    if (dCut > lo && qz - zlow - R > -hi)
      dCut = dmin(dCut, sweepPiece(s, 2, qx, qy, qz, dx, dy, dz, lo, hi, tol));
  } else {
    dCut = sweepPiece(s, 0, qx, qy, qz, dx, dy, dz, lo, hi, tol);
  }
  double dShank = hi;
  if (s.shankR > 0) {
    // The shank starts at shankBottom: points below its lowest pose by more than hi are clear.
    if (qz - zlow - s.shankBottom > -hi)
      dShank = sweepPiece(s, 1, qx, qy, qz, dx, dy, dz, lo, hi, tol);
  }
  if (s.neckR > 0 && dShank > lo && qz - zlow - s.neckBottom > -hi)
    dShank = dmin(dShank, sweepPiece(s, 3, qx, qy, qz, dx, dy, dz, lo, hi, tol));
  *cutOnly = dCut;
  *shankOnly = dShank;
  return dmin(dCut, dShank);
}

struct PrimResult {
  uint32_t flags;
  float at[3];  // a workpiece point where the flag was raised
};

// Applies one primitive to one allocated brick (pool slot `slot`, brick origin voxel bi0,bj0,bk0).
// Returns the finding flags raised (and where, in `at`).
VOXCAM_HD_INLINE uint32_t cutBrickVoxel(const StockView& g, const ToolShape& s,
                                        const CutPrimitive& c, double ca, double sa,
                                        uint32_t slot, int li, int lj, int lk, int bi0, int bj0,
                                        int bk0, double tol, float* at) {
  const int i = bi0 + li, j = bj0 + lj, k = bk0 + lk;
  if (i >= g.nx || j >= g.ny || k >= g.nz) return 0;
  const size_t idx = size_t(slot) * kBV + li + kB * (lj + kB * lk);
  const uint8_t old = g.pool[idx];
  if (old == 0) return 0;
  const double x = g.ox + g.voxel * i, y = g.oy + g.voxel * j, z = g.oz + g.voxel * k;
  double dCut, dShank;
  const double d = sweptDistance(s, c, ca, sa, x, y, z, -g.w, g.w, tol, &dCut, &dShank);
  const uint8_t nv = encodeCut(d, g.w);
  if (nv >= old) return 0;
  g.pool[idx] = nv;
  g.moves[idx] = c.move;
  uint32_t flags = 0;
  if (int(old) - int(nv) >= kFindingBytes) {
    flags |= kFlagChanged;
    // The shank is the closer piece here and alone removes at least kFindingBytes.
    if (dShank < dCut && int(old) - int(encodeCut(dShank, g.w)) >= kFindingBytes)
      flags |= kFlagShank;
    at[0] = float(x);
    at[1] = float(y);
    at[2] = float(z);
  }
  return flags;
}

// Engagement (issue 25): where a removed voxel goes in its move's record. Per move a run of
// bins along its path (one per voxel of length for a straight 3-axis line, one for anything
// else), each with the removed material (volume fraction × 65536, the Stock::insideVolume
// measure) and the span of heights above the tip of voxels whose centre went from material to
// air; per move the span of lateral offsets of those voxels (left of the feed direction > 0).
// Heights and offsets are in 1/8 voxel.
struct EngageView {
  unsigned long long* mass;  // per bin
  int* hlo;                  // per bin
  int* hhi;
  int* slo;  // per move
  int* shi;
  const uint32_t* binStart;  // per move, n + 1 entries
  const uint32_t* massOf;    // 256 entries: volume fraction of a byte × 65536
};

// Bin (relative to its move's first), height above the tip and lateral offset (both mm) of a
// voxel at workpiece (x, y, z) removed by primitive c with `nbins` bins. A voxel is binned at the
// tool position where the tool's front reaches it (horizontal motion: the tip passes it less the
// half chord of the tool's circle at that offset and height), so a change of the material (a
// step in a wall) shows at the tool position that feels it.
VOXCAM_HD_INLINE void engageLocate(const ToolShape& s, const CutPrimitive& c, double x, double y,
                                   double z, uint32_t nbins, uint32_t* bin, double* h,
                                   double* lat) {
  double pm[3];
  toMachine(c.axis, c.ca, c.sa, x, y, z, pm);
  const double qx = pm[0] - c.p0[0], qy = pm[1] - c.p0[1], qz = pm[2] - c.p0[2];
  const double dx = c.p1[0] - c.p0[0], dy = c.p1[1] - c.p0[1], dz = c.p1[2] - c.p0[2];
  const double lh = sqrt(dx * dx + dy * dy);
  double t;
  if (lh > 1e-9) {
    const double ux = dx / lh, uy = dy / lh;
    const double u = qx * ux + qy * uy;
    *lat = ux * qy - uy * qx;
    const double h0 = qz - dclamp(u / lh, 0.0, 1.0) * dz;
    const double r = profileRadius(s, dclamp(h0, 0.0, s.p3z));
    const double half = sqrt(dmax(r * r - *lat * *lat, 0.0));
    t = dclamp((u - half) / lh, 0.0, 1.0);
    // Descending: a voxel under the tool goes when the tip comes down to it.
    if (dz < 0 && qz < 0) t = dmax(t, dclamp(qz / dz, 0.0, 1.0));
  } else {
    *lat = qx;
    t = fabs(dz) > 1e-12 ? dclamp(qz / dz, 0.0, 1.0) : 0.0;
  }
  *h = qz - t * dz;
  uint32_t b = uint32_t(t * double(nbins));
  *bin = b >= nbins ? nbins - 1 : b;
}

// Bricks (inclusive index ranges) a primitive's swept body can reach inside the material box
// [mlo, mhi] (mm) whose material lies within radius mr of the primitive's rotation axis (X or Y).
struct BrickRange {
  int i0, i1, j0, j1, k0, k1;
  VOXCAM_HD_INLINE bool empty() const { return i0 > i1 || j0 > j1 || k0 > k1; }
};

// The workpiece box [wlo, whi] holding the machine-frame box [lo, hi] of primitive c, with the two
// coordinates across the rotation axis first clamped to [-mr, mr] (any material point lies within
// mr of the axis in every frame rotated about it). False: nothing of the box can hold material.
VOXCAM_HD_INLINE bool machineBoxToWorkpiece(const CutPrimitive& c, double* lo, double* hi,
                                            double mr, double* wlo, double* whi) {
  const int along = c.axis == 0 ? 0 : 1;  // the rotation axis: unchanged by the rotation
  for (int a = 0; a < 3; ++a) {
    if (a == along) continue;
    lo[a] = dmax(lo[a], -mr);
    hi[a] = dmin(hi[a], mr);
    if (lo[a] > hi[a]) return false;
  }
  for (int a = 0; a < 3; ++a) {
    wlo[a] = a == along ? lo[a] : 1e300;
    whi[a] = a == along ? hi[a] : -1e300;
  }
  for (int corner = 0; corner < 4; ++corner) {
    const bool u = corner & 1, v = corner & 2;
    double q[3], w[3];
    q[0] = (along == 0 || u) ? hi[0] : lo[0];
    q[1] = (along == 0 ? u : v) ? hi[1] : lo[1];
    q[2] = v ? hi[2] : lo[2];
    toWorkpiece(c.axis, c.ca, c.sa, q[0], q[1], q[2], w);
    for (int a = 0; a < 3; ++a) {
      if (a == along) continue;
      wlo[a] = dmin(wlo[a], w[a]);
      whi[a] = dmax(whi[a], w[a]);
    }
  }
  return true;
}

VOXCAM_HD_INLINE BrickRange primBricks(const StockView& g, const ToolShape& s,
                                       const CutPrimitive& c, const double* mlo,
                                       const double* mhi, double mr) {
  const double top =
      dmax(dmax(s.cutTop, s.shankR > 0 ? s.shankTop : 0.0), s.neckR > 0 ? s.neckTop : 0.0);
  double lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = dmin(c.p0[a], c.p1[a]);
    hi[a] = dmax(c.p0[a], c.p1[a]);
  }
  lo[0] -= s.radius;
  hi[0] += s.radius;
  lo[1] -= s.radius;
  hi[1] += s.radius;
  hi[2] += top;
  const double margin = g.w + g.voxel;
  BrickRange r{1, 0, 1, 0, 1, 0};
  double wlo[3], whi[3];
  if (!machineBoxToWorkpiece(c, lo, hi, mr, wlo, whi)) return r;
  const double o[3] = {g.ox, g.oy, g.oz};
  const int n[3] = {g.nx, g.ny, g.nz};
  int b0[3], b1[3];
  for (int a = 0; a < 3; ++a) {
    const double l = dmax(wlo[a], mlo[a]) - margin, h = dmin(whi[a], mhi[a]) + margin;
    if (l > h) return r;
    const double fl = floor((l - o[a]) / g.voxel), fh = ceil((h - o[a]) / g.voxel);
    const int il = int(dclamp(fl, 0.0, double(n[a] - 1)));
    const int ih = int(dclamp(fh, 0.0, double(n[a] - 1)));
    if (fh < 0 || fl > n[a] - 1) return r;
    b0[a] = il / kB;
    b1[a] = ih / kB;
  }
  r.i0 = b0[0];
  r.i1 = b1[0];
  r.j0 = b0[1];
  r.j1 = b1[1];
  r.k0 = b0[2];
  r.k1 = b1[2];
  return r;
}

}  // namespace voxcam::simulator::detail
