#pragma once
// Non-owning view of an SdfGrid's sparse-brick layout, with the element math that both CPU loops
// and CUDA kernels use (VOXCAM_HD). No Eigen here: device code includes it.
#include <cstdint>

#include "core/hd.h"

namespace voxcam {

constexpr int kSdfBrick = 8;  // voxels per brick edge
constexpr uint32_t kSdfBrickOutside = 0;
constexpr uint32_t kSdfBrickInside = 1;

struct SdfGridView {
  const uint32_t* table = nullptr;  // brick tags / pool index + 2
  const uint8_t* pool = nullptr;    // kSdfBrick³ bytes per allocated brick, x fastest
  int nx = 0, ny = 0, nz = 0;       // voxels
  int bx = 0, by = 0, bz = 0;       // bricks
  double ox = 0, oy = 0, oz = 0;    // origin (voxel 0 centre), mm
  double voxel = 1;                 // mm

  VOXCAM_HD_INLINE uint8_t get(int i, int j, int k) const {
    if (i < 0 || j < 0 || k < 0 || i >= nx || j >= ny || k >= nz) return 0;
    const int b = (i / kSdfBrick) + bx * ((j / kSdfBrick) + by * (k / kSdfBrick));
    const uint32_t t = table[b];
    if (t == kSdfBrickOutside) return 0;
    if (t == kSdfBrickInside) return 255;
    const int li = i % kSdfBrick, lj = j % kSdfBrick, lk = k % kSdfBrick;
    return pool[size_t(t - 2) * (kSdfBrick * kSdfBrick * kSdfBrick) +
                li + kSdfBrick * (lj + kSdfBrick * lk)];
  }

  // Trilinear byte value at world (x, y, z) mm.
  VOXCAM_HD_INLINE float sample(double x, double y, double z) const {
    const double gx = (x - ox) / voxel, gy = (y - oy) / voxel, gz = (z - oz) / voxel;
    // Beyond one voxel outside the grid every stencil voxel is 0; returning early also keeps the
    // int conversions below defined for far (or NaN) points.
    if (!(gx > -1.0 && gy > -1.0 && gz > -1.0 && gx < nx && gy < ny && gz < nz)) return 0.0f;
    const double fx0 = gx < 0 ? double(int(gx) - 1) : double(int(gx));
    const double fy0 = gy < 0 ? double(int(gy) - 1) : double(int(gy));
    const double fz0 = gz < 0 ? double(int(gz) - 1) : double(int(gz));
    const int i = int(fx0), j = int(fy0), k = int(fz0);
    const float tx = float(gx - fx0), ty = float(gy - fy0), tz = float(gz - fz0);
    float c000, c100, c010, c110, c001, c101, c011, c111;
    constexpr int kLast = kSdfBrick - 1;
    if (i >= 0 && j >= 0 && k >= 0 && i + 1 < nx && j + 1 < ny && k + 1 < nz &&
        i % kSdfBrick != kLast && j % kSdfBrick != kLast && k % kSdfBrick != kLast) {
      // The stencil lies in one brick (7/8 of the cases per axis): one table read, not eight.
      const uint32_t t = table[(i / kSdfBrick) + bx * ((j / kSdfBrick) + by * (k / kSdfBrick))];
      if (t < 2) return t == kSdfBrickInside ? 255.0f : 0.0f;
      const uint8_t* c = pool + size_t(t - 2) * (kSdfBrick * kSdfBrick * kSdfBrick) +
                         i % kSdfBrick + kSdfBrick * (j % kSdfBrick + kSdfBrick * (k % kSdfBrick));
      constexpr int sy = kSdfBrick, sz = kSdfBrick * kSdfBrick;
      c000 = c[0], c100 = c[1], c010 = c[sy], c110 = c[sy + 1];
      c001 = c[sz], c101 = c[sz + 1], c011 = c[sz + sy], c111 = c[sz + sy + 1];
    } else {
      c000 = get(i, j, k), c100 = get(i + 1, j, k);
      c010 = get(i, j + 1, k), c110 = get(i + 1, j + 1, k);
      c001 = get(i, j, k + 1), c101 = get(i + 1, j, k + 1);
      c011 = get(i, j + 1, k + 1), c111 = get(i + 1, j + 1, k + 1);
    }
    const float c00 = c000 + tx * (c100 - c000), c10 = c010 + tx * (c110 - c010);
    const float c01 = c001 + tx * (c101 - c001), c11 = c011 + tx * (c111 - c011);
    const float c0 = c00 + ty * (c10 - c00), c1 = c01 + ty * (c11 - c01);
    return c0 + tz * (c1 - c0);
  }

  // Gradient of the trilinear byte field at world (x, y, z), bytes per mm, by central differences
  // over ±h mm, h = half a voxel: wide enough to smooth one cell's kinks, narrow for the ramp.
  VOXCAM_HD_INLINE void gradient(double x, double y, double z, double& gx, double& gy,
                                 double& gz) const {
    const double h = 0.5 * voxel, s = 1.0 / (2.0 * h);
    gx = (double(sample(x + h, y, z)) - double(sample(x - h, y, z))) * s;
    gy = (double(sample(x, y + h, z)) - double(sample(x, y - h, z))) * s;
    gz = (double(sample(x, y, z + h)) - double(sample(x, y, z - h))) * s;
  }
};

}  // namespace voxcam
