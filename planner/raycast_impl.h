#pragma once
// Element math of the height-map ray cast (VOXCAM_HD), shared by machining_plane.cpp and
// raycast_cuda.cu so both backends produce the same floats.
#include <cmath>
#include <limits>

#include "core/hd.h"
#include "core/sdf_grid_view.h"

namespace voxcam::planner::detail {

// Bilinear byte value of layer k at grid coordinates (gx, gy) (already floored into i, j, tx, ty).
VOXCAM_HD_INLINE float layerValue(const SdfGridView& g, int i, int j, int k, float tx, float ty) {
  const float c00 = g.get(i, j, k), c10 = g.get(i + 1, j, k);
  const float c01 = g.get(i, j + 1, k), c11 = g.get(i + 1, j + 1, k);
  const float a = c00 + tx * (c10 - c00), b = c01 + tx * (c11 - c01);
  return a + ty * (b - a);
}

// The ray's stencil: the grid column (i, j) at or below (x, y) and the fractions (tx, ty) to the
// next; false when the bilinear stencil lies wholly outside the grid.
struct RayCell {
  int i, j;
  float tx, ty;
};
VOXCAM_HD_INLINE bool rayCell(const SdfGridView& g, double x, double y, RayCell& c) {
  const double gx = (x - g.ox) / g.voxel, gy = (y - g.oy) / g.voxel;
  const double fx = floor(gx), fy = floor(gy);
  if (fx < -1 || fy < -1 || fx >= g.nx || fy >= g.ny) return false;
  c.i = int(fx), c.j = int(fy);
  c.tx = float(gx - fx), c.ty = float(gy - fy);
  return true;
}

// The largest value(ii, jj) over the stencil's four columns that lie in the grid, or -1: the
// highest brick (castDown) or voxel layer (the host cast's finer table) a ray must start above.
template <typename F>
VOXCAM_HD_INLINE int stencilMax(const SdfGridView& g, const RayCell& c, F&& value) {
  int top = -1;
  for (int dj = 0; dj <= 1; ++dj)
    for (int di = 0; di <= 1; ++di) {
      const int ii = c.i + di, jj = c.j + dj;
      if (ii < 0 || jj < 0 || ii >= g.nx || jj >= g.ny) continue;
      const int t = value(ii, jj);
      top = t > top ? t : top;
    }
  return top;
}

// The march of castDown from layer k, where all four stencil columns are 0 at and above k (or
// k = nz): the crossing is the same from any such k, so a caller with a finer skip table than
// castDown's may start lower.
VOXCAM_HD_INLINE float marchDown(const SdfGridView& g, const RayCell& c, int k, double zTop,
                                 double zBottom) {
  const float kNaN = std::numeric_limits<float>::quiet_NaN();
  const double kTopD = floor((zTop - g.oz) / g.voxel);
  if (kTopD < k) k = int(kTopD);
  if (k >= g.nz) k = g.nz;  // layer nz is outside the grid: 0
  const int kBottom = int(ceil((zBottom - g.oz) / g.voxel)) - 1;
  float above = k >= g.nz ? 0.0f : layerValue(g, c.i, c.j, k, c.tx, c.ty);
  if (above >= 128.0f) return float(g.oz + g.voxel * k);  // starts inside (plane inside the part)
  for (int kk = k - 1; kk >= kBottom && kk >= -1; --kk) {
    const float v = kk < 0 ? 0.0f : layerValue(g, c.i, c.j, kk, c.tx, c.ty);
    if (v >= 128.0f) {
      // f(z) linear between layer kk (v) and kk+1 (above); root of f = 128.
      const double t = double(v - 128.0f) / double(v - above);
      return float(g.oz + g.voxel * (kk + t));
    }
    above = v;
  }
  return kNaN;
}

// z (mm) of the first 128 crossing going down the vertical line (x, y) from zTop, or NaN. The
// trilinear sample (SdfGridView::sample) at fixed x, y is linear in z between voxel layers, so the
// crossing between the last layer below 128 and the first at or above is exact. topBrick is the
// column skip table (topBricks()).
VOXCAM_HD_INLINE float castDown(const SdfGridView& g, const int* topBrick, double x, double y,
                                double zTop, double zBottom) {
  const float kNaN = std::numeric_limits<float>::quiet_NaN();
  RayCell c;
  if (!rayCell(g, x, y, c)) return kNaN;
  // Highest brick any of the four columns of the stencil touches.
  const int top = stencilMax(
      g, c, [&](int ii, int jj) { return topBrick[ii / kSdfBrick + g.bx * (jj / kSdfBrick)]; });
  if (top < 0) return kNaN;
  return marchDown(g, c, (top + 1) * kSdfBrick, zTop, zBottom);  // the brick above: all zero
}

}  // namespace voxcam::planner::detail
