#pragma once
// A bounding-volume hierarchy of the part's triangles for one question the measurement asks of
// every residual sample (measure.cpp, correctResidual): is any part triangle within r of q? The
// host answers it with the CGAL MeshQuery; the CUDA backend pre-filters it on the device with the
// VOXCAM_HD query below, so the host asks CGAL only where the device finds a triangle near
// (measure_post_cuda.cu). Plain structs and pointers, no Eigen: shared by host and device.
//
// Conservative by construction: node boxes are the exact min / max of their triangles'
// coordinates, the point-triangle distance is Ericson's closest point in double, and a NaN (a
// degenerate triangle) counts as "within". Units mm.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/hd.h"

namespace voxcam::simulator::detail {

struct BvhNode {
  double lo[3], hi[3];
  // Leaf: count > 0 triangles from `first` (in PartBvh::tri order). Inner: count == 0, children
  // at this index + 1 and at `first`.
  uint32_t first, count;
};

// Squared distance from q to the triangle (a, b, c) (Ericson, Real-Time Collision Detection
// 5.1.5: the Voronoi region of q, then the closest point).
VOXCAM_HD_INLINE double pointTriangleDist2(const double* q, const double* a, const double* b,
                                           const double* c) {
  double ab[3], ac[3], ap[3], cp[3];
  for (int i = 0; i < 3; ++i) {
    ab[i] = b[i] - a[i];
    ac[i] = c[i] - a[i];
    ap[i] = q[i] - a[i];
  }
  auto dot = [](const double* x, const double* y) { return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]; };
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) {
    for (int i = 0; i < 3; ++i) cp[i] = a[i];
  } else {
    double bp[3];
    for (int i = 0; i < 3; ++i) bp[i] = q[i] - b[i];
    const double d3 = dot(ab, bp), d4 = dot(ac, bp);
    if (d3 >= 0 && d4 <= d3) {
      for (int i = 0; i < 3; ++i) cp[i] = b[i];
    } else {
      const double vc = d1 * d4 - d3 * d2;
      double cq[3];
      for (int i = 0; i < 3; ++i) cq[i] = q[i] - c[i];
      const double d5 = dot(ab, cq), d6 = dot(ac, cq);
      if (vc <= 0 && d1 >= 0 && d3 <= 0) {
        const double t = d1 / (d1 - d3);
        for (int i = 0; i < 3; ++i) cp[i] = a[i] + t * ab[i];
      } else if (d6 >= 0 && d5 <= d6) {
        for (int i = 0; i < 3; ++i) cp[i] = c[i];
      } else {
        const double vb = d5 * d2 - d1 * d6;
        const double va = d3 * d6 - d5 * d4;
        if (vb <= 0 && d2 >= 0 && d6 <= 0) {
          const double t = d2 / (d2 - d6);
          for (int i = 0; i < 3; ++i) cp[i] = a[i] + t * ac[i];
        } else if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
          const double t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
          for (int i = 0; i < 3; ++i) cp[i] = b[i] + t * (c[i] - b[i]);
        } else {
          const double den = 1.0 / (va + vb + vc);
          const double v = vb * den, w = vc * den;
          for (int i = 0; i < 3; ++i) cp[i] = a[i] + ab[i] * v + ac[i] * w;
        }
      }
    }
  }
  const double dx = q[0] - cp[0], dy = q[1] - cp[1], dz = q[2] - cp[2];
  return dx * dx + dy * dy + dz * dz;
}

// Is any triangle within r of q (distance <= r, NaN counting as within)? Depth-first with an
// explicit stack; `tri` holds 9 doubles per triangle.
VOXCAM_HD_INLINE bool anyTriangleWithin(const BvhNode* nodes, const double* tri, const double* q,
                                        double r) {
  if (!(r >= 0)) return false;
  const double r2 = r * r;
  uint32_t stack[64];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const BvhNode& nd = nodes[stack[--top]];
    double b2 = 0;
    for (int i = 0; i < 3; ++i) {
      const double e = q[i] < nd.lo[i] ? nd.lo[i] - q[i] : (q[i] > nd.hi[i] ? q[i] - nd.hi[i] : 0);
      b2 += e * e;
    }
    if (b2 > r2) continue;
    if (nd.count > 0) {
      for (uint32_t k = nd.first; k < nd.first + nd.count; ++k) {
        const double* t = tri + 9 * size_t(k);
        if (!(pointTriangleDist2(q, t, t + 3, t + 6) > r2)) return true;
      }
    } else {
      const uint32_t self = uint32_t(&nd - nodes);
      if (top + 2 > 64) return true;  // deeper than the build makes it: be conservative
      stack[top++] = nd.first;
      stack[top++] = self + 1;
    }
  }
  return false;
}

// Host build: median split on the longest axis of the centroids, leaves of up to 4 triangles.
// `verts` 9 doubles per triangle in mesh order; the result's tri is reordered with the nodes.
struct PartBvh {
  std::vector<BvhNode> nodes;
  std::vector<double> tri;
};
PartBvh buildPartBvh(const std::vector<double>& verts);

}  // namespace voxcam::simulator::detail
