#pragma once
// Element math of the gouge-free update (section 4.3, steps 2–8), shared by gouge_free.cpp and
// gouge_free_cuda.cu. The cutter is a precomputed stencil: for each sub-cell offset of the CL
// point, rows of height-map cells under the cutter with the cutter's height above its tip there
// (Cutter::heightAt of the exact distance from the CL axis to the cell centre). Plain pointers.
#include <cstdint>

#include "core/hd.h"

namespace voxcam::planner::detail {

constexpr float kNoMaterial = -1e30f;  // padded / NaN height-map cells

struct KernelRow {
  int dj;   // cell row offset from the CL point's cell
  int i0;   // first cell column offset
  int n;    // cells in the row
  int off;  // index of the row's first height in the kernel's h array
};

// A padded height map (pad cells of kNoMaterial on every side) with a cutter stencil.
struct DropView {
  const float* map = nullptr;  // (nx + 2 pad) × (ny + 2 pad), i fastest
  int nx = 0, ny = 0, pad = 0, pitch = 0;
  // Cells outside the map a CL point's cell may lie and still have its whole stencil inside the
  // padded array (pad − reach). The padding is twice the stencil reach, so a cutter that overlaps
  // the map by any amount is evaluated; only one farther away than its reach reads no material.
  int margin = 0;
  int sub = 1;                     // lattice points per cell per axis
  const int* setStart = nullptr;   // sub² + 1 offsets into rows
  const KernelRow* rows = nullptr;
  const float* h = nullptr;        // cutter height above the tip per stencil cell, mm
};

VOXCAM_HD_INLINE long long floorDiv(long long a, long long b) {
  long long q = a / b;
  if ((a % b != 0) && ((a < 0) != (b < 0))) --q;
  return q;
}

VOXCAM_HD_INLINE bool insideMargin(const DropView& d, long long ci, long long cj) {
  return ci >= -d.margin && cj >= -d.margin && ci <= d.nx - 1 + d.margin &&
         cj <= d.ny - 1 + d.margin;
}

// Lowest tip z at lattice point (a, b) (units of spacing/sub from cell (0, 0)) that keeps every
// stencil cell at or below the cutter: max over cells of (map(cell) − h). kNoMaterial when nothing
// lies under the cutter.
VOXCAM_HD_INLINE float dropZ(const DropView& d, long long a, long long b) {
  const long long ci = floorDiv(a, d.sub), cj = floorDiv(b, d.sub);
  if (!insideMargin(d, ci, cj)) return kNoMaterial;
  const int f = int(a - ci * d.sub) + d.sub * int(b - cj * d.sub);
  float m = kNoMaterial;
  for (int r = d.setStart[f]; r < d.setStart[f + 1]; ++r) {
    const KernelRow row = d.rows[r];
    const float* hp = d.map + (cj + d.pad + row.dj) * d.pitch + (ci + d.pad + row.i0);
    const float* kh = d.h + row.off;
    float rm = kNoMaterial;
#if !defined(__CUDA_ARCH__)
#pragma omp simd reduction(max : rm)
#endif
    for (int q = 0; q < row.n; ++q) {
      const float v = hp[q] - kh[q];
      rm = v > rm ? v : rm;
    }
    m = rm > m ? rm : m;
  }
  return m;
}

}  // namespace voxcam::planner::detail
