#pragma once
// The exact mesh drop's per-point math (planner/mesh_drop.h), written once for MeshDrop::dropZ on
// the host and the CUDA kernel of mesh_drop_cuda.cu: plain doubles, no Eigen, no std:: calls that
// differ between host and device. Bit-identical results need the same operation order on both
// sides: no FMA contraction (mesh_drop.cpp is built with -ffp-contract=off, mesh_drop_cuda.cu with
// --fmad=false, planner/CMakeLists.txt), sqrt and division are IEEE-rounded on both, and
// hypot (not correctly rounded in CUDA's libdevice) is not used.
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "core/hd.h"

namespace voxcam::planner::detail {

// One upward-looking triangle of the drop (MeshDrop's constructor fills them).
struct MeshDropTri {
  double ax, ay, az, bx, by, bz, cx, cy, cz;
  double nx, ny, nz;  // unit normal, nz > 0 (facet contact); zero for a vertical triangle
  double x0, y0, x1, y1, zmax;
};

// A slab of a plane bounding a set of triangles (one triangle or a bucket's): every corner p has
// |(p − s) − ((p − s)·n) n| <= r and hlo <= (p − s)·n <= hhi, n a unit vector (MeshDrop's
// constructor pads them outward). A cylinder of radius r about the axis n through s.
struct MeshDropSlab {
  double sx, sy, sz, nx, ny, nz, r, hlo, hhi;
};

// Buckets per side of a block, meshDropZ's coarse skip.
constexpr int kMeshDropBlock = 4;

// Which contacts meshDropZ solves: the ball's and the flat end's closed forms, or the convex
// profile of any other cutter (MeshDropProfile).
enum class MeshDropShape : int { Ball, Flat, Profile };

// A cutter's profile h(ρ), the height of its cutting surface above the tip at radius ρ (mm;
// core/cutter.h eq. 4.7), when h is convex and nondecreasing on [0, R]: the bottom cone
// h = k1·ρ for ρ <= r1, the torus h = cz − R2·√(1 − σ²), σ = (ρ − cr)/R2 from s1 = sin β1 to
// s2 = cos β2 (σ = sin φ), for r1 < ρ <= r2, and the upper cone h = z2 + k3·(ρ − r2) for
// r2 < ρ < R; h = zTop from R on (the flutes rise straight above the profile). Any piece may be
// empty (r1 = 0, r2 = r1, R = r2); slopes: k1 = tan β1, the torus tan φ, k3 = cot β2.
struct MeshDropProfile {
  double r1 = 0, k1 = 0;
  double r2 = 0, cr = 0, cz = 0, R2 = 0, s1 = 0, s2 = 1;
  double z2 = 0, k3 = 0;
  double R = 0, zTop = 0;
};

// The drop's tables as raw pointers (host or device memory) and the grid parameters.
struct MeshDropView {
  const MeshDropTri* tris = nullptr;
  const int* start = nullptr;  // CSR over buckets: nbx·nby + 1 entries
  const int* items = nullptr;  // triangle per item, highest first in each bucket
  const double* itemTop = nullptr;
  const double* bucketTop = nullptr;
  const MeshDropSlab* triSlab = nullptr;     // per triangle
  const MeshDropSlab* bucketSlab = nullptr;  // per bucket, over its items' triangles
  const double* blockTop = nullptr;          // per block of kMeshDropBlock² buckets
  const MeshDropSlab* blockSlab = nullptr;   // per block, over its buckets' triangles
  int nBlockX = 0;                           // blocks per row: ⌈nbx / kMeshDropBlock⌉
  size_t nTris = 0, nItems = 0;
  double ox = 0, oy = 0, bucket = 1, radius = 0;
  int nbx = 0, nby = 0;
  MeshDropShape shape = MeshDropShape::Ball;
  MeshDropProfile profile;  // Profile only
};

// triDrop out of line on the host: it runs for few of the triangles a query tests, and inlined
// into meshDropZ's pruning loop it made that loop a few % slower (gcc 12). Inlined on the device.
#if defined(__CUDA_ARCH__)
#define VOXCAM_HD_OUTLINE VOXCAM_HD_INLINE
#else
#define VOXCAM_HD_OUTLINE VOXCAM_HD inline __attribute__((noinline))
#endif

VOXCAM_HD_INLINE double dropInf() { return HUGE_VAL; }
// std::max's semantics (the first argument when neither is less), on host and device.
VOXCAM_HD_INLINE double dmax(double a, double b) { return a < b ? b : a; }
// floor(v) as an int in [lo, hi], lo for NaN: far and non-finite points index no out-of-range
// bucket (a plain int(v) is undefined beyond int's range and differs between host and device).
VOXCAM_HD_INLINE int clampFloor(double v, int lo, int hi) {
  v = floor(v);
  if (!(v >= lo)) return lo;
  if (v > hi) return hi;
  return int(v);
}

// Plan-view barycentric inside test (the triangle is not vertical), with a relative slack so a
// contact exactly on an edge is not lost between facet and edge (the edge catches it anyway).
VOXCAM_HD_INLINE bool insideXy(const MeshDropTri& t, double px, double py) {
  const double d = (t.bx - t.ax) * (t.cy - t.ay) - (t.cx - t.ax) * (t.by - t.ay);
  if (d == 0) return false;
  const double u = ((t.bx - px) * (t.cy - py) - (t.cx - px) * (t.by - py)) / d;
  const double v = ((t.cx - px) * (t.ay - py) - (t.ax - px) * (t.cy - py)) / d;
  const double w = 1 - u - v;
  constexpr double kEps = -1e-12;
  return u >= kEps && v >= kEps && w >= kEps;
}

// Ball of radius R, centre over (x, y): highest centre z touching segment a-b, or -inf.
VOXCAM_HD_INLINE double ballEdge(double ax, double ay, double az, double bx, double by, double bz,
                                 double x, double y, double R) {
  const double ex = bx - ax, ey = by - ay, ez = bz - az;
  const double l2 = ex * ex + ey * ey;
  if (l2 < 1e-24) return -dropInf();  // vertical edge: its upper corner is the contact
  const double l = sqrt(l2);
  const double ux = ex / l, uy = ey / l;
  const double wx = x - ax, wy = y - ay;
  const double d = ux * wy - uy * wx;  // plan distance from the edge's line
  if (fabs(d) >= R) return -dropInf();
  const double rr = sqrt(R * R - d * d);  // the ball's section in the edge's vertical plane
  const double m = ez / l;                // slope along the edge
  const double k = sqrt(1 + m * m);
  const double tc = ux * wx + uy * wy;
  const double t = tc + rr * m / k;  // foot of the contact on the edge
  if (t < 0 || t > l) return -dropInf();
  return az + m * tc + rr * k;
}

// Flat disc of radius R, centre (x, y): highest z where segment a-b crosses the disc's rim.
VOXCAM_HD_INLINE double flatEdge(double ax, double ay, double az, double bx, double by, double bz,
                                 double x, double y, double R) {
  const double ex = bx - ax, ey = by - ay;
  const double wx = ax - x, wy = ay - y;
  const double A = ex * ex + ey * ey;
  if (A < 1e-24) return -dropInf();
  const double B = 2 * (ex * wx + ey * wy), C = wx * wx + wy * wy - R * R;
  const double disc = B * B - 4 * A * C;
  if (disc < 0) return -dropInf();
  const double s = sqrt(disc);
  double best = -dropInf();
  const double t0 = (-B - s) / (2 * A), t1 = (-B + s) / (2 * A);
  if (t0 >= 0 && t0 <= 1) best = dmax(best, az + t0 * (bz - az));
  if (t1 >= 0 && t1 <= 1) best = dmax(best, az + t1 * (bz - az));
  return best;
}

// Squared distance from p to triangle abc (Ericson, Real-Time Collision Detection 5.1.5): no
// square root, so it is a cheap exact test of whether a ball meets the triangle at all. Sums of
// three products left to right.
VOXCAM_HD_INLINE double pointTriangleDist2(double px, double py, double pz, const MeshDropTri& t) {
  const double abx = t.bx - t.ax, aby = t.by - t.ay, abz = t.bz - t.az;
  const double acx = t.cx - t.ax, acy = t.cy - t.ay, acz = t.cz - t.az;
  const double apx = px - t.ax, apy = py - t.ay, apz = pz - t.az;
  auto dot = [](double a0, double a1, double a2, double b0, double b1, double b2) {
    return a0 * b0 + a1 * b1 + a2 * b2;
  };
  auto sq = [](double a0, double a1, double a2) { return a0 * a0 + a1 * a1 + a2 * a2; };
  const double d1 = dot(abx, aby, abz, apx, apy, apz), d2 = dot(acx, acy, acz, apx, apy, apz);
  if (d1 <= 0 && d2 <= 0) return sq(apx, apy, apz);
  const double bpx = px - t.bx, bpy = py - t.by, bpz = pz - t.bz;
  const double d3 = dot(abx, aby, abz, bpx, bpy, bpz), d4 = dot(acx, acy, acz, bpx, bpy, bpz);
  if (d3 >= 0 && d4 <= d3) return sq(bpx, bpy, bpz);
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double s = d1 / (d1 - d3);
    return sq(apx - s * abx, apy - s * aby, apz - s * abz);
  }
  const double cpx = px - t.cx, cpy = py - t.cy, cpz = pz - t.cz;
  const double d5 = dot(abx, aby, abz, cpx, cpy, cpz), d6 = dot(acx, acy, acz, cpx, cpy, cpz);
  if (d6 >= 0 && d5 <= d6) return sq(cpx, cpy, cpz);
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double s = d2 / (d2 - d6);
    return sq(apx - s * acx, apy - s * acy, apz - s * acz);
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double s = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return sq(bpx - s * (t.cx - t.bx), bpy - s * (t.cy - t.by), bpz - s * (t.cz - t.bz));
  }
  const double denom = 1.0 / (va + vb + vc);
  const double sb = vb * denom, sc = vc * denom;
  return sq(apx - abx * sb - acx * sc, apy - aby * sb - acy * sc, apz - abz * sb - acz * sc);
}

VOXCAM_HD_INLINE double dmin(double a, double b) { return b < a ? b : a; }

// h(ρ) of the profile for ρ >= 0 (zTop from R on).
VOXCAM_HD_INLINE double profileHeight(const MeshDropProfile& p, double rho) {
  if (rho >= p.R) return p.zTop;
  if (rho <= p.r1) return p.k1 * rho;
  if (rho <= p.r2) {  // here R2 > 0: the torus is not empty
    const double s = dmin((rho - p.cr) / p.R2, 1.0);
    return p.cz - p.R2 * sqrt((1 - s) * (1 + s));
  }
  return dmin(p.z2 + p.k3 * (rho - p.r2), p.zTop);
}

// meshDropZ's skip test for a profile: is a point at height `top`, plan distance² d2 from the
// axis, on or below the cutter's surface with the tip at `tip`? h is nondecreasing, so a point
// farther out is below it too.
VOXCAM_HD_INLINE bool profileBelow(const MeshDropProfile& p, double top, double tip, double d2) {
  if (top <= tip) return true;  // h >= 0
  if (top > tip + p.zTop) return false;
  return top <= tip + profileHeight(p, sqrt(d2));
}

// The profile on a plane of unit normal n (nz > 0): the highest tip touching the plane, and the
// plan point (px, py) of the contact. The contact lies uphill of the axis at the radius ρ where
// the profile's slope h′(ρ) equals the plane's, tan θ = nh / nz (nh = |n.xy| = sin θ): at the tip
// where the bottom cone is as steep (ρ = 0), on the torus where sin φ = sin θ (ρ = cr + R2·nh,
// h = cz − R2·cos θ; also the kink at r1 when the torus is empty), else at the rim (ρ = R).
VOXCAM_HD_INLINE double profilePlane(const MeshDropProfile& p, const MeshDropTri& t, double x,
                                     double y, double& px, double& py) {
  const double nh = sqrt(t.nx * t.nx + t.ny * t.ny);
  double rho = 0, h = 0;
  if (nh <= p.k1 * t.nz) {
    rho = 0, h = 0;
  } else if (nh < p.s2) {
    rho = p.cr + p.R2 * nh, h = p.cz - p.R2 * t.nz;
  } else {
    rho = p.R, h = p.zTop;
  }
  px = x, py = y;
  if (rho > 0) px = x - rho * (t.nx / nh), py = y - rho * (t.ny / nh);
  return t.az - (t.nx * (px - t.ax) + t.ny * (py - t.ay)) / t.nz - h;
}

// Along an edge rising with slope m >= 0 whose line passes at plan distance ad from the axis, the
// tip needed to touch its point at plan distance s past the foot (ρ = √(ad² + s²)) is
// f(s) = z(s) − h(ρ), concave in s (h convex and nondecreasing, ρ convex in s); uphill of the
// foot f′(s) = m − h′(ρ)·s/ρ decreases. A value of the sign of f′ at radius ρ on profile piece
// `piece` (0 bottom cone, 1 torus, 2 upper cone): m − h′(ρ)·u, u = s/ρ (1 at ρ = 0, its limit
// past the foot), the torus' times cos φ so that its vertical tangent at σ = 1 stays finite.
VOXCAM_HD_INLINE double profileEdgeSlope(const MeshDropProfile& p, int piece, double rho, double ad,
                                         double m) {
  const double u = rho > 0 ? sqrt(dmax((rho - ad) * (rho + ad), 0.0)) / rho : 1.0;
  if (piece == 1) {
    const double s = dmax(dmin((rho - p.cr) / p.R2, 1.0), 0.0);
    return m * sqrt((1 - s) * (1 + s)) - s * u;
  }
  return m - (piece == 0 ? p.k1 : p.k3) * u;
}

// h(ρ), and in `slope` h′(ρ): at a kink the slope on its inner side (`outer` false) or on its
// outer side (`outer` true; +inf at R, where the flutes rise straight up). Either is a
// supergradient there, which is all the tangent bounds below need.
VOXCAM_HD_INLINE double profileHeightSlope(const MeshDropProfile& p, double rho, bool outer,
                                           double& slope) {
  if (outer ? rho < p.r1 : rho <= p.r1) {
    slope = p.k1;
    return p.k1 * rho;
  }
  if (outer ? rho < p.r2 : rho <= p.r2) {
    const double s = dmax(dmin((rho - p.cr) / p.R2, 1.0), 0.0);
    const double c = sqrt((1 - s) * (1 + s));
    slope = s / c;  // +inf at s = 1
    return p.cz - p.R2 * c;
  }
  if (outer ? rho < p.R : rho <= p.R) {
    slope = p.k3;
    return dmin(p.z2 + p.k3 * (rho - p.r2), p.zTop);
  }
  slope = dropInf();
  return p.zTop;
}

// The root of f′ on the torus, in σ ∈ [lo, hi] where it changes sign: f′(s) = 0 ⟺
// P(σ) = σ²·(ρ² − ad²) − m²·ρ²·(1 − σ²) = 0, ρ = cr + R2·σ (the squares of h′·s and m·ρ, both
// >= 0, times cos² φ): a quartic, solved by Newton's method kept inside a bracket that each step
// shrinks (bisection where a step would leave it). P is smooth up to σ = 1 (the vertical tangent
// of a corner radius meeting a straight flank), so the steps converge quadratically: a step
// below 1e-12 leaves an error at rounding. The drop is stationary at the root, so an error δ in
// the radius moves it by O(δ²).
VOXCAM_HD_INLINE double torusEdgeRoot(const MeshDropProfile& p, double ad, double m, double lo,
                                      double hi) {
  const double m2 = m * m, R2 = p.R2;
  double s = 0.5 * (lo + hi);
  for (int it = 0; it < 100; ++it) {
    const double rho = p.cr + R2 * s;
    const double q2 = (rho - ad) * (rho + ad), c2 = (1 - s) * (1 + s);
    const double P = s * s * q2 - m2 * rho * rho * c2;
    const double dP = 2 * s * q2 + 2 * s * s * rho * R2 - 2 * m2 * rho * (R2 * c2 - s * rho);
    if (P < 0)
      lo = s;
    else
      hi = s;
    const double step = P / dP;
    if (fabs(step) <= 1e-12) return dmax(dmin(s - step, hi), lo);  // converged (not NaN)
    double n = s - step;
    if (!(n > lo && n < hi)) n = 0.5 * (lo + hi);
    if (!(hi - lo > 1e-15)) return n;
    s = n;
  }
  return s;
}

// The profile against segment a-b (corners x, y, z), centre over (x, y): the highest tip
// touching the segment, or -inf where that cannot be above `best` (the caller keeps the higher
// of the two). The edge is taken uphill (m >= 0),
// so f′ > 0 before the foot and the maximum of the concave f lies on the part of the segment in
// the cutter's disk past the foot, [sA, s1]: at one of its ends, at a kink of the profile, or at
// the root of f′ on a smooth piece (a cone's in closed form, the torus' by torusEdgeRoot).
VOXCAM_HD_INLINE double profileEdge(const MeshDropProfile& p, const double* a, const double* b,
                                    double x, double y, double best) {
  if (a[2] > b[2]) {
    const double* t = a;
    a = b, b = t;
  }
  const double ex = b[0] - a[0], ey = b[1] - a[1], ez = b[2] - a[2];
  const double l2 = ex * ex + ey * ey;
  if (l2 < 1e-24) return -dropInf();  // vertical edge: its upper corner is the contact
  const double l = sqrt(l2);
  const double ux = ex / l, uy = ey / l;
  const double wx = x - a[0], wy = y - a[1];
  const double d = ux * wy - uy * wx, d2 = d * d, ad = fabs(d);
  const double R = p.R;
  if (d2 >= R * R) return -dropInf();
  const double tc = ux * wx + uy * wy;  // the foot, from a along the edge
  const double m = ez / l;
  const double w = sqrt(R * R - d2);  // half the chord of the disk along the edge's line
  const double s0 = dmax(-tc, -w), s1 = dmin(l - tc, w);
  if (!(s0 <= s1)) return -dropInf();
  // Every point of the chord is at least ad from the axis and at most as high as at s1.
  const double zEnd = a[2] + ez * ((tc + s1) / l);
  if (profileBelow(p, zEnd, best, d2)) return -dropInf();
  double s = s1;  // where f is highest on [sA, s1]
  const double sA = dmax(s0, 0.0);
  if (sA < s1) {
    const double rhoA = sqrt(d2 + sA * sA), rho1 = dmin(sqrt(d2 + s1 * s1), R);
    // f is concave, so it lies below its tangents at the chord's ends: where f falls from sA or
    // still rises at s1, that end is the maximum; else where the tangents cross bounds it, and
    // most edges under a cutter resting nearby end here, below `best`, with no root to solve.
    double hA = 0, h1 = 0;
    const double fA = a[2] + ez * ((tc + sA) / l) - profileHeightSlope(p, rhoA, false, hA);
    const double gA = m - hA * (rhoA > 0 ? sA / rhoA : 0.0);
    if (!(gA > 0)) return fA;
    const double f1 = a[2] + ez * ((tc + s1) / l) - profileHeightSlope(p, rho1, true, h1);
    const double g1 = m - h1 * (s1 / rho1);
    if (!(g1 < 0)) return f1;
    double bound = fA + gA * (s1 - sA);  // the tangent at s1 is vertical at the rim
    if (h1 < dropInf()) {
      const double sx = dmax(dmin((f1 - fA + gA * sA - g1 * s1) / (gA - g1), s1), sA);
      bound = dmin(fA + gA * (sx - sA), f1 + g1 * (sx - s1));
    }
    if (bound + 1e-9 <= best) return -dropInf();  // a margin far above the bound's rounding
    // The piece holding rhoA, then piece by piece outward until f′ turns negative.
    int piece = rhoA < p.r1 ? 0 : (rhoA < p.r2 ? 1 : 2);
    double lo = rhoA, sLo = sA;
    bool found = false;
    if (!(profileEdgeSlope(p, piece, rhoA, ad, m) > 0)) {
      s = sA, found = true;  // f decreases on the whole chord
    }
    while (!found) {
      const double end = piece == 0 ? p.r1 : (piece == 1 ? p.r2 : R);
      const double hi = dmin(end, rho1);
      const double sHi = end < rho1 ? sqrt(dmax((end - ad) * (end + ad), 0.0)) : s1;
      if (!(profileEdgeSlope(p, piece, hi, ad, m) < 0)) {
        if (end >= rho1) {
          s = s1;  // f rises to the chord's end
          break;
        }
        // f′ >= 0 at this piece's end: on to the next non-empty piece; a kink if f′ < 0 there.
        piece = piece == 0 && p.r2 > p.r1 ? 1 : 2;
        lo = end, sLo = sHi;
        if (!(profileEdgeSlope(p, piece, lo, ad, m) > 0)) {
          s = sLo;
          break;
        }
        continue;
      }
      // f′ changes sign inside this piece, between lo and hi.
      double root = 0;
      if (piece == 1) {
        const double sl = dmax(dmin((lo - p.cr) / p.R2, 1.0), 0.0);
        const double sh = dmax(dmin((hi - p.cr) / p.R2, 1.0), 0.0);
        const double rho = p.cr + p.R2 * torusEdgeRoot(p, ad, m, sl, sh);
        root = sqrt(dmax((rho - ad) * (rho + ad), 0.0));
      } else {
        // A cone of slope k: s/ρ = m/k, s = ad·m/√(k² − m²).
        const double k = piece == 0 ? p.k1 : p.k3;
        root = k > m ? ad * m / sqrt((k - m) * (k + m)) : sHi;
      }
      s = dmax(dmin(root, sHi), sLo);
      break;
    }
  }
  return a[2] + ez * ((tc + s) / l) - profileHeight(p, sqrt(d2 + s * s));
}

// The drop on one triangle: the higher of `best` and the triangle's contact (Ball or Flat).
template <MeshDropShape S>
VOXCAM_HD_OUTLINE double triDrop(double R, const MeshDropTri& t, double x, double y, double best) {
  const double* c[3] = {&t.ax, &t.bx, &t.cx};  // corners: x, y, z contiguous
  if constexpr (S == MeshDropShape::Ball) {
    // Centre heights; the tip is R lower (best is returned untouched when nothing is higher).
    double zc = -dropInf();
    for (int k = 0; k < 3; ++k) {
      const double dx = x - c[k][0], dy = y - c[k][1], d2 = dx * dx + dy * dy;
      if (d2 < R * R) zc = dmax(zc, c[k][2] + sqrt(R * R - d2));
    }
    for (int k = 0; k < 3; ++k) {
      const int e = (k + 1) % 3;
      zc = dmax(zc, ballEdge(c[k][0], c[k][1], c[k][2], c[e][0], c[e][1], c[e][2], x, y, R));
    }
    if (t.nz > 0) {
      const double z = t.az + (R - t.nx * (x - t.ax) - t.ny * (y - t.ay)) / t.nz;
      if (z > zc && insideXy(t, x - R * t.nx, y - R * t.ny)) zc = z;
    }
    return dmax(best, zc - R);
  } else {
    double z = best;
    for (int k = 0; k < 3; ++k) {
      const double dx = x - c[k][0], dy = y - c[k][1];
      if (dx * dx + dy * dy <= R * R) z = dmax(z, c[k][2]);
    }
    for (int k = 0; k < 3; ++k) {
      const int e = (k + 1) % 3;
      z = dmax(z, flatEdge(c[k][0], c[k][1], c[k][2], c[e][0], c[e][1], c[e][2], x, y, R));
    }
    if (t.nz > 0) {
      // The plane's highest point over the disc lies on its rim, uphill from the centre.
      const double gx = -t.nx / t.nz, gy = -t.ny / t.nz, g = sqrt(gx * gx + gy * gy);
      const double px = g > 0 ? x + R * gx / g : x, py = g > 0 ? y + R * gy / g : y;
      const double zp = t.az + gx * (px - t.ax) + gy * (py - t.ay);
      if (zp > z && insideXy(t, px, py)) z = zp;
    }
    return z;
  }
}

// The same for a profile: its corners, its facet (profilePlane, where the contact falls inside
// the triangle) and its edges (profileEdge). On triangle ∩ disk the tip needed to touch a point,
// z − h(ρ), is concave, so its maximum is the facet's stationary point or lies on an edge.
VOXCAM_HD_OUTLINE double triDropProfile(const MeshDropProfile& p, const MeshDropTri& t, double x,
                                        double y, double best) {
  const double* c[3] = {&t.ax, &t.bx, &t.cx};
  double z = best;
  // The corners; and with them a bound from concavity: over the plan triangle f(q) = z(q) −
  // h(|q − c|) lies below its tangent plane at a corner v inside the disk, f(v) + g·(q − v),
  // g = ∇z − h′(ρ_v)·(v − c)/ρ_v (0 for −h at the axis), whose maximum over the triangle is at a
  // corner. Most triangles a query meets lie a little below the cutter (within a few of their
  // sizes): the smallest of those maxima is below `best` for nearly all, which skips their
  // facet and edges.
  double fv[3], gx[3], gy[3];
  bool plane[3];  // a tangent plane at this corner: inside the disk, and a finite slope
  for (int k = 0; k < 3; ++k) {
    const double dx = c[k][0] - x, dy = c[k][1] - y, d2 = dx * dx + dy * dy;
    plane[k] = false;
    if (!(d2 <= p.R * p.R)) continue;
    const double rho = sqrt(d2);
    double slope = 0;
    fv[k] = c[k][2] - profileHeightSlope(p, rho, false, slope);
    z = dmax(z, fv[k]);
    const double w = rho > 0 ? slope / rho : 0.0;
    plane[k] = w < dropInf();  // not a vertical tangent (a corner on a torus' rim)
    gx[k] = -w * dx, gy[k] = -w * dy;
  }
  if (t.nz > 0) {
    const double zx = -t.nx / t.nz, zy = -t.ny / t.nz;  // ∇z of the plane
    double bound = dropInf();
    for (int k = 0; k < 3; ++k) {
      if (!plane[k]) continue;
      const double ux = zx + gx[k], uy = zy + gy[k];
      double up = 0;  // the plane's rise from v to the highest corner
      for (int j = 0; j < 3; ++j)
        up = dmax(up, ux * (c[j][0] - c[k][0]) + uy * (c[j][1] - c[k][1]));
      bound = dmin(bound, fv[k] + up);
    }
    if (bound + 1e-9 <= z) return z;  // a margin far above the bound's rounding
  }
  if (t.nz > 0) {
    double px = x, py = y;
    const double zp = profilePlane(p, t, x, y, px, py);
    if (zp > z && insideXy(t, px, py)) z = zp;
  }
  for (int k = 0; k < 3; ++k) z = dmax(z, profileEdge(p, c[k], c[(k + 1) % 3], x, y, z));
  return z;
}

// The drop on the triangle's whole plane (a bound on the drop on the triangle).
template <MeshDropShape S>
VOXCAM_HD_INLINE double planeDrop(const MeshDropView& v, const MeshDropTri& t, double x, double y) {
  if constexpr (S == MeshDropShape::Profile) {
    double px, py;
    return profilePlane(v.profile, t, x, y, px, py);
  } else {
    const double zp = t.az - (t.nx * (x - t.ax) + t.ny * (y - t.ay)) / t.nz;
    if constexpr (S == MeshDropShape::Ball) return zp + v.radius / t.nz - v.radius;  // centre R off
    return zp + v.radius * sqrt(t.nx * t.nx + t.ny * t.ny) / t.nz;  // the rim uphill
  }
}

// Is a point at height `top`, plan distance² d2 from the axis, on or below the cutter's surface
// with the tip at `tip`? top <= tip + h(d), h(d) = R − √(R² − d²) for the ball and 0 for the
// flat: no sqrt needed (profileBelow for a profile).
template <MeshDropShape S>
VOXCAM_HD_INLINE bool below(const MeshDropView& v, double top, double tip, double d2) {
  if constexpr (S == MeshDropShape::Flat) {
    return top <= tip;
  } else if constexpr (S == MeshDropShape::Ball) {
    const double u = tip + v.radius - top;  // how far the centre is above `top`
    return u >= 0 && v.radius * v.radius - d2 <= u * u;
  } else {
    return profileBelow(v.profile, top, tip, d2);
  }
}

// triDrop for the view's shape (the tests' drop on every triangle).
VOXCAM_HD_INLINE double triDropFor(const MeshDropView& v, const MeshDropTri& t, double x, double y,
                                   double best) {
  if (v.shape == MeshDropShape::Ball) return triDrop<MeshDropShape::Ball>(v.radius, t, x, y, best);
  if (v.shape == MeshDropShape::Flat) return triDrop<MeshDropShape::Flat>(v.radius, t, x, y, best);
  return triDropProfile(v.profile, t, x, y, best);
}

// Margin (mm) of slabClear over the ball's radius: far above the rounding of the slab test and
// of pointTriangleDist2 (~1e-13 mm on a part of 100 mm), so a skip by slabClear is a triangle
// the pointTriangleDist2 test of meshDropZ skips too, and the drop keeps its bits.
constexpr double kSlabMargin = 1e-6;

// Does the ball of radius Re about (x, y, cz) stay clear of the slab's cylinder? Its distance
// to the cylinder is √(dh² + max(0, ρ − r)²), dh the distance along n past [hlo, hhi], ρ across.
VOXCAM_HD_INLINE bool slabClear(const MeshDropSlab& q, double x, double y, double cz, double Re,
                                double Re2) {
  const double wx = x - q.sx, wy = y - q.sy, wz = cz - q.sz;
  const double h = wx * q.nx + wy * q.ny + wz * q.nz;
  const double dh = dmax(dmax(h - q.hhi, q.hlo - h), 0.0);
  if (dh >= Re) return true;
  const double rho2 = wx * wx + wy * wy + wz * wz - h * h;
  const double lim = q.r + sqrt(Re2 - dh * dh);
  return rho2 >= lim * lim;
}

// A bound on the tip a profile centred over (x, y) needs to touch any point of the slab's
// cylinder (its axis n leaning less than ~87° from +z): those points lie below the cylinder's
// upper plane, z <= Zup(q), so the tip needed at plan point q is at most F(q) = Zup(q) −
// h(|q − c|), concave on the cutter's disk, and below its tangent plane at the slab's plan
// centre s: F(s) + |∇F(s)|·reach over the cylinder's plan reach (r across the axis plus the
// extent along it). +inf where s lies outside the disk or the tangent there is vertical.
VOXCAM_HD_INLINE double profileSlabBound(const MeshDropProfile& p, const MeshDropSlab& q, double x,
                                         double y) {
  if (!(q.nz > 0.05) || !(q.r < dropInf())) return dropInf();
  const double dx = q.sx - x, dy = q.sy - y, d2 = dx * dx + dy * dy;
  if (!(d2 <= p.R * p.R)) return dropInf();
  const double rho = sqrt(d2);
  double slope = 0;
  const double h = profileHeightSlope(p, rho, false, slope);
  const double w = rho > 0 ? slope / rho : 0.0;
  if (!(w < dropInf())) return dropInf();
  const double gx = -q.nx / q.nz - w * dx, gy = -q.ny / q.nz - w * dy;
  const double reach = q.r + dmax(fabs(q.hlo), fabs(q.hhi));
  return q.sz + q.hhi / q.nz - h + sqrt(gx * gx + gy * gy) * reach;
}

// MeshDrop::dropZ for one shape: lowest gouge-free tip z at (x, y), or atLeast when that is
// higher. A separate instance per shape, so the ball's loop is the one it was before profiles.
// kStop (MeshDrop::belowMany): returns as soon as a triangle holds the tip at stopAt or higher,
// a value >= stopAt then (not the drop); below stopAt the result is the drop's bits.
template <MeshDropShape S, bool kStop = false>
VOXCAM_HD_INLINE double meshDropZFor(const MeshDropView& view, double x, double y, double atLeast,
                                     double stopAt = 0) {
  constexpr bool kBall = S == MeshDropShape::Ball, kProfile = S == MeshDropShape::Profile;
  const MeshDropView v = view;  // a local the out-of-line calls cannot see: kept in registers
  const double R = v.radius, R2 = R * R;
  const double Re = R + kSlabMargin, Re2 = Re * Re;
  const int ci0 = clampFloor((x - R - v.ox) / v.bucket, 0, v.nbx);
  const int ci1 = clampFloor((x + R - v.ox) / v.bucket, -1, v.nbx - 1);
  const int cj0 = clampFloor((y - R - v.oy) / v.bucket, 0, v.nby);
  const int cj1 = clampFloor((y + R - v.oy) / v.bucket, -1, v.nby - 1);
  double best = atLeast;
  // The blocks the cutter reaches (at most 8 × 8, as a bucket is at least R / 10), tested once
  // with the starting bound by the bucket tests below: both only skip more as `best` rises, so
  // a block skipped here has every bucket skipped by them later, and the buckets are still
  // visited in the same order.
  constexpr int kB = kMeshDropBlock;
  const int bi0 = ci0 / kB, bj0 = cj0 / kB;
  const int bw = ci1 >= ci0 ? ci1 / kB - bi0 + 1 : 0, bh = cj1 >= cj0 ? cj1 / kB - bj0 + 1 : 0;
  const bool masked = bw <= 8 && bh <= 8;
  uint64_t keep = ~uint64_t(0);  // bit 8q + p: block (bi0 + p, bj0 + q)
  if (masked) {
    keep = 0;
    const double side = kB * v.bucket;
    for (int q = 0; q < bh; ++q) {
      const double y0 = v.oy + (bj0 + q) * side;
      const double dy = dmax(dmax(y0 - y, 0.0), y - y0 - side);
      for (int p = 0; p < bw; ++p) {
        const size_t k = size_t(bi0 + p) + size_t(v.nBlockX) * size_t(bj0 + q);
        const double x0 = v.ox + (bi0 + p) * side;
        const double dx = dmax(dmax(x0 - x, 0.0), x - x0 - side);
        const double d2 = dx * dx + dy * dy;
        const bool skip = d2 > R2 || below<S>(v, v.blockTop[k], best, d2) ||
                          (kBall && v.blockTop[k] < best + R &&
                           slabClear(v.blockSlab[k], x, y, best + R, Re, Re2)) ||
                          (kProfile && profileSlabBound(v.profile, v.blockSlab[k], x, y) + 1e-9 <=
                                           best);
        if (!skip) keep |= uint64_t(1) << (8 * q + p);
      }
    }
  }
  for (int j = cj0; j <= cj1; ++j) {
    const double by0 = v.oy + j * v.bucket;
    const double bdy = dmax(dmax(by0 - y, 0.0), y - by0 - v.bucket);
    const uint64_t rowKeep = masked ? keep >> (8 * (j / kB - bj0)) : ~uint64_t(0);
    for (int i = ci0; i <= ci1; ++i) {
      if (masked && !((rowKeep >> (i / kB - bi0)) & 1)) {
        i = (i / kB) * kB + kB - 1;  // the block's last bucket: the loop goes on at the next
        continue;
      }
      const size_t b = size_t(i) + size_t(v.nbx) * size_t(j);
      // The bucket's square is no nearer than this to the axis: where the cutter clears its
      // highest corner there, it clears all its triangles (items are sorted highest first).
      const double bx0 = v.ox + i * v.bucket;
      const double bdx = dmax(dmax(bx0 - x, 0.0), x - bx0 - v.bucket);
      const double bd2 = bdx * bdx + bdy * bdy;
      if (bd2 > R2 || below<S>(v, v.bucketTop[b], best, bd2)) continue;
      // Triangles wholly below the ball's centre lift it only by meeting it (the last test
      // below): on a smooth patch a bucket's slab is thin, and most of the buckets the test above
      // keeps are skipped here with all their triangles.
      if (kBall && v.bucketTop[b] < best + R && slabClear(v.bucketSlab[b], x, y, best + R, Re, Re2))
        continue;
      // A profile: the slab's tangent bound (profileSlabBound, a margin far above its rounding).
      if (kProfile && profileSlabBound(v.profile, v.bucketSlab[b], x, y) + 1e-9 <= best) continue;
      const int kEnd = v.start[b + 1];  // not re-read after each out-of-line call
      for (int k = v.start[b]; k < kEnd; ++k) {
        if (below<S>(v, v.itemTop[k], best, bd2)) break;
        const int ti = v.items[k];
        // The same per triangle, before its 136 bytes are read (itemTop[k] is its zmax).
        if (kBall && v.itemTop[k] < best + R && slabClear(v.triSlab[ti], x, y, best + R, Re, Re2))
          continue;
        if (kProfile && profileSlabBound(v.profile, v.triSlab[ti], x, y) + 1e-9 <= best) continue;
        const MeshDropTri& t = v.tris[ti];
        // A triangle in several buckets may be met again: it is then no longer above the
        // cutter (best already holds its drop) and costs only the tests below. A triangle that
        // lifts the tip has a point above the cutter, in a bucket whose test keeps it.
        const double dx = dmax(dmax(t.x0 - x, 0.0), x - t.x1);
        const double dy = dmax(dmax(t.y0 - y, 0.0), y - t.y1);
        const double d2 = dx * dx + dy * dy;
        if (d2 > R2 || below<S>(v, t.zmax, best, d2)) continue;
        // The drop on the triangle's whole plane bounds the drop on the triangle.
        if (t.nz > 0.05 && planeDrop<S>(v, t, x, y) <= best) continue;
        // A ball lifts above `best` only on a triangle that meets the region above its lower
        // half; a triangle wholly below the centre does that only by meeting the ball itself.
        // On a convex patch every facet's plane passes the plane test, this one rejects all but
        // the few the ball really touches.
        if (kBall && t.zmax < best + R && pointTriangleDist2(x, y, best + R, t) >= R2) continue;
        if constexpr (S == MeshDropShape::Profile)
          best = triDropProfile(v.profile, t, x, y, best);
        else
          best = triDrop<S>(R, t, x, y, best);
        if constexpr (kStop) {
          if (best >= stopAt) return best;
        }
      }
    }
  }
  return best;
}

// MeshDrop::dropZ: meshDropZFor of the view's shape.
VOXCAM_HD_INLINE double meshDropZ(const MeshDropView& v, double x, double y, double atLeast) {
  if (v.shape == MeshDropShape::Ball) return meshDropZFor<MeshDropShape::Ball>(v, x, y, atLeast);
  if (v.shape == MeshDropShape::Flat) return meshDropZFor<MeshDropShape::Flat>(v, x, y, atLeast);
  return meshDropZFor<MeshDropShape::Profile>(v, x, y, atLeast);
}

}  // namespace voxcam::planner::detail
