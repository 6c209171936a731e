#pragma once
// Element math of the voxelizer shared by voxelize.cpp and voxelize_cuda.cu (VOXCAM_HD): the
// point-triangle distance, the column crossing test with its tie rule, and the byte encoding.
// Plain doubles, no Eigen: device code includes this.
#include <cstdint>

#include "core/hd.h"

namespace voxcam::vox {

struct Tri {
  double a[3], b[3], c[3];
};

VOXCAM_HD_INLINE double dot3(const double* u, const double* v) {
  return u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
}

// Squared distance from p to triangle t (Ericson, Real-Time Collision Detection 5.1.5).
VOXCAM_HD_INLINE double pointTriangleDist2(const double* p, const Tri& t) {
  double ab[3], ac[3], ap[3];
  for (int k = 0; k < 3; ++k) {
    ab[k] = t.b[k] - t.a[k];
    ac[k] = t.c[k] - t.a[k];
    ap[k] = p[k] - t.a[k];
  }
  double q[3];
  const double d1 = dot3(ab, ap), d2 = dot3(ac, ap);
  if (d1 <= 0 && d2 <= 0) {
    for (int k = 0; k < 3; ++k) q[k] = t.a[k];
  } else {
    double bp[3];
    for (int k = 0; k < 3; ++k) bp[k] = p[k] - t.b[k];
    const double d3 = dot3(ab, bp), d4 = dot3(ac, bp);
    double cp[3];
    for (int k = 0; k < 3; ++k) cp[k] = p[k] - t.c[k];
    const double d5 = dot3(ab, cp), d6 = dot3(ac, cp);
    const double vc = d1 * d4 - d3 * d2;
    const double vb = d5 * d2 - d1 * d6;
    const double va = d3 * d6 - d5 * d4;
    if (d3 >= 0 && d4 <= d3) {
      for (int k = 0; k < 3; ++k) q[k] = t.b[k];
    } else if (d6 >= 0 && d5 <= d6) {
      for (int k = 0; k < 3; ++k) q[k] = t.c[k];
    } else if (vc <= 0 && d1 >= 0 && d3 <= 0) {
      const double v = d1 / (d1 - d3);
      for (int k = 0; k < 3; ++k) q[k] = t.a[k] + v * ab[k];
    } else if (vb <= 0 && d2 >= 0 && d6 <= 0) {
      const double w = d2 / (d2 - d6);
      for (int k = 0; k < 3; ++k) q[k] = t.a[k] + w * ac[k];
    } else if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
      const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
      for (int k = 0; k < 3; ++k) q[k] = t.b[k] + w * (t.c[k] - t.b[k]);
    } else {
      const double denom = 1.0 / (va + vb + vc);
      const double v = vb * denom, w = vc * denom;
      for (int k = 0; k < 3; ++k) q[k] = t.a[k] + ab[k] * v + ac[k] * w;
    }
  }
  double d[3];
  for (int k = 0; k < 3; ++k) d[k] = p[k] - q[k];
  return dot3(d, d);
}

// 2D edge function of (px, py) against the directed edge u→v, with Simulation-of-Simplicity ties:
// the column is perturbed by (ε, ε²), so an exact zero is decided by the edge direction. Never 0
// for a non-degenerate edge; the same value (negated) for the reversed edge when computed from the
// same endpoints, which makes shared edges count for exactly one of their two triangles.
VOXCAM_HD_INLINE int edgeSign(double ux, double uy, double vx, double vy, double px, double py) {
  const double e = (vx - ux) * (py - uy) - (vy - uy) * (px - ux);
  if (e > 0) return 1;
  if (e < 0) return -1;
  // d/dε of e at p + (ε, ε²): −(vy − uy) first, then (vx − ux).
  if (vy != uy) return vy < uy ? 1 : -1;
  if (vx != ux) return vx > ux ? 1 : -1;
  return 0;
}

// Canonical edge orientation: evaluate lexicographically smaller endpoint first so both triangles
// sharing an edge compute bit-identical values.
VOXCAM_HD_INLINE int edgeSignCanon(const double* u, const double* v, double px, double py) {
  const bool swap = (u[0] > v[0]) || (u[0] == v[0] && u[1] > v[1]);
  if (swap) return -edgeSign(v[0], v[1], u[0], u[1], px, py);
  return edgeSign(u[0], u[1], v[0], v[1], px, py);
}

// Does the vertical line through (px, py) cross triangle t? Writes the crossing z. Triangles with
// a degenerate xy projection never count (a generic line misses them).
VOXCAM_HD_INLINE bool columnCrossing(const Tri& t, double px, double py, double* z) {
  const int s0 = edgeSignCanon(t.a, t.b, px, py);
  const int s1 = edgeSignCanon(t.b, t.c, px, py);
  const int s2 = edgeSignCanon(t.c, t.a, px, py);
  if (s0 == 0 || s1 == 0 || s2 == 0) return false;
  if (!(s0 == s1 && s1 == s2)) return false;
  // Barycentric z on the xy projection.
  const double x0 = t.a[0], y0 = t.a[1];
  const double x1 = t.b[0] - x0, y1 = t.b[1] - y0, x2 = t.c[0] - x0, y2 = t.c[1] - y0;
  const double den = x1 * y2 - x2 * y1;
  if (den == 0) return false;
  const double qx = px - x0, qy = py - y0;
  const double l1 = (qx * y2 - x2 * qy) / den, l2 = (x1 * qy - qx * y1) / den;
  *z = t.a[2] + l1 * (t.b[2] - t.a[2]) + l2 * (t.c[2] - t.a[2]);
  return true;
}

// SdfGrid's byte: clamp(round(128 − 128·d/w), 0, 255).
VOXCAM_HD_INLINE uint8_t encodeByte(double d, double w) {
  double v = 128.0 - 128.0 * d / w;
  v = v < 0 ? 0 : (v > 255 ? 255 : v);
  return uint8_t(int(v + 0.5));
}

// Number of crossings strictly below z among n values (odd: z is inside).
VOXCAM_HD_INLINE int crossingsBelow(const double* zs, int n, double z) {
  int c = 0;
  for (int i = 0; i < n; ++i) c += (zs[i] < z);
  return c;
}

}  // namespace voxcam::vox
