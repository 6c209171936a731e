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
  bool ball = true;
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

// The drop on one triangle: the higher of `best` and the triangle's contact.
VOXCAM_HD_OUTLINE double triDrop(bool ball, double R, const MeshDropTri& t, double x, double y,
                                 double best) {
  const double* c[3] = {&t.ax, &t.bx, &t.cx};  // corners: x, y, z contiguous
  if (ball) {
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
  }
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

// The drop on the triangle's whole plane (a bound on the drop on the triangle).
VOXCAM_HD_INLINE double planeDrop(const MeshDropView& v, const MeshDropTri& t, double x, double y) {
  const double zp = t.az - (t.nx * (x - t.ax) + t.ny * (y - t.ay)) / t.nz;
  if (v.ball) return zp + v.radius / t.nz - v.radius;             // the centre R from the plane
  return zp + v.radius * sqrt(t.nx * t.nx + t.ny * t.ny) / t.nz;  // the rim uphill
}

// Is a point at height `top`, plan distance² d2 from the axis, on or below the cutter's surface
// with the tip at `tip`? top <= tip + h(d), h(d) = R − √(R² − d²) for the ball and 0 for the
// flat: no sqrt needed.
VOXCAM_HD_INLINE bool below(const MeshDropView& v, double top, double tip, double d2) {
  if (!v.ball) return top <= tip;
  const double u = tip + v.radius - top;  // how far the centre is above `top`
  return u >= 0 && v.radius * v.radius - d2 <= u * u;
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

// MeshDrop::dropZ: lowest gouge-free tip z at (x, y), or atLeast when that is higher.
VOXCAM_HD_INLINE double meshDropZ(const MeshDropView& view, double x, double y, double atLeast) {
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
        const bool skip = d2 > R2 || below(v, v.blockTop[k], best, d2) ||
                          (v.ball && v.blockTop[k] < best + R &&
                           slabClear(v.blockSlab[k], x, y, best + R, Re, Re2));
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
      if (bd2 > R2 || below(v, v.bucketTop[b], best, bd2)) continue;
      // Triangles wholly below the ball's centre lift it only by meeting it (the last test
      // below): on a smooth patch a bucket's slab is thin, and most of the buckets the test above
      // keeps are skipped here with all their triangles.
      if (v.ball && v.bucketTop[b] < best + R &&
          slabClear(v.bucketSlab[b], x, y, best + R, Re, Re2))
        continue;
      const int kEnd = v.start[b + 1];  // not re-read after each out-of-line call
      for (int k = v.start[b]; k < kEnd; ++k) {
        if (below(v, v.itemTop[k], best, bd2)) break;
        const int ti = v.items[k];
        // The same per triangle, before its 136 bytes are read (itemTop[k] is its zmax).
        if (v.ball && v.itemTop[k] < best + R && slabClear(v.triSlab[ti], x, y, best + R, Re, Re2))
          continue;
        const MeshDropTri& t = v.tris[ti];
        // A triangle in several buckets may be met again: it is then no longer above the
        // cutter (best already holds its drop) and costs only the tests below. A triangle that
        // lifts the tip has a point above the cutter, in a bucket whose test keeps it.
        const double dx = dmax(dmax(t.x0 - x, 0.0), x - t.x1);
        const double dy = dmax(dmax(t.y0 - y, 0.0), y - t.y1);
        const double d2 = dx * dx + dy * dy;
        if (d2 > R2 || below(v, t.zmax, best, d2)) continue;
        // The drop on the triangle's whole plane bounds the drop on the triangle.
        if (t.nz > 0.05 && planeDrop(v, t, x, y) <= best) continue;
        // A ball lifts above `best` only on a triangle that meets the region above its lower
        // half; a triangle wholly below the centre does that only by meeting the ball itself.
        // On a convex patch every facet's plane passes the plane test, this one rejects all but
        // the few the ball really touches.
        if (v.ball && t.zmax < best + R && pointTriangleDist2(x, y, best + R, t) >= R2) continue;
        best = triDrop(v.ball, R, t, x, y, best);
      }
    }
  }
  return best;
}

}  // namespace voxcam::planner::detail
