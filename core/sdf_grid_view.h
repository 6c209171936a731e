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
    const double fx0 = gx < 0 ? double(int(gx) - 1) : double(int(gx));
    const double fy0 = gy < 0 ? double(int(gy) - 1) : double(int(gy));
    const double fz0 = gz < 0 ? double(int(gz) - 1) : double(int(gz));
    const int i = int(fx0), j = int(fy0), k = int(fz0);
    const float tx = float(gx - fx0), ty = float(gy - fy0), tz = float(gz - fz0);
    const float c000 = get(i, j, k), c100 = get(i + 1, j, k);
    const float c010 = get(i, j + 1, k), c110 = get(i + 1, j + 1, k);
    const float c001 = get(i, j, k + 1), c101 = get(i + 1, j, k + 1);
    const float c011 = get(i, j + 1, k + 1), c111 = get(i + 1, j + 1, k + 1);
    const float c00 = c000 + tx * (c100 - c000), c10 = c010 + tx * (c110 - c010);
    const float c01 = c001 + tx * (c101 - c001), c11 = c011 + tx * (c111 - c011);
    const float c0 = c00 + ty * (c10 - c00), c1 = c01 + ty * (c11 - c01);
    return c0 + tz * (c1 - c0);
  }
};

}  // namespace voxcam
