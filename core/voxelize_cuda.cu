// CUDA twin of the CPU brick loop of voxelize.cpp: the same vox:: element math, the same triangle
// bins and allocation marks (prepared on the host), so both produce the same bytes.
// Narrow band (the default):
//   1. one block per allocated brick, one thread per voxel: min distance over the column's
//      triangles, staged in shared memory with their band boxes and unit normals (box and plane
//      culls as the CPU loop), and the inside parity of every voxel from the same staged
//      triangles (64 columns × triangles over all threads, XORed into 8-layer masks): no crossing
//      lists, so no limit on crossings and no per-column buffer;
//   2. one thread per brick column: uniform tags of its other bricks by the parity of their first
//      voxels.
// Supersample:
//   1. one thread per sub-column: its sorted crossings (at most kMaxCross);
//   2. one block per allocated brick, one thread per voxel: inside fraction of its sub-samples;
//   3. one thread per other brick: uniform tag by the parity of its first voxel.
#include <cuda_runtime.h>

#include <algorithm>
#include <cstdlib>
#include <cub/device/device_radix_sort.cuh>
#include <cub/device/device_scan.cuh>
#include <mutex>
#include <string>
#include <utility>

#include "core/cuda_buffer.cuh"
#include "core/cuda_steps.h"
#include "core/errors.h"
#include "core/memory.h"
#include "core/voxelize.h"
#include "core/voxelize_setup.h"

namespace voxcam::vox {

namespace {

constexpr int kB = 8;
constexpr int kMaxCross = 32;

using cuda::check;

template <typename T>
using Buf = cuda::DeviceBuffer<T>;

struct Params {
  int nx, ny, nz, bx, by, bz, sub;
  double ox, oy, oz, voxel, w, band;
};

__device__ __forceinline__ double subOff(int s, int sub) { return (s + 0.5) / sub - 0.5; }

__global__ void crossingsKernel(Params p, const Tri* tris, const uint32_t* colStart,
                                const uint32_t* colTris, double* cz, int* cn, int* overflow) {
  const int side = kB * p.sub;
  const long long g = blockIdx.x * (long long)blockDim.x + threadIdx.x;
  const long long total = (long long)p.bx * p.by * side * side;
  if (g >= total) return;
  const long long col = g / (side * side);
  const int local = int(g % (side * side));
  const int u = local % side, v = local / side;
  const int cbx = int(col % p.bx), cby = int(col / p.bx);
  const int i = cbx * kB + u / p.sub, j = cby * kB + v / p.sub;
  const double px = p.ox + p.voxel * (i + subOff(u % p.sub, p.sub));
  const double py = p.oy + p.voxel * (j + subOff(v % p.sub, p.sub));
  double* out = cz + g * kMaxCross;
  int n = 0;
  for (uint32_t q = colStart[col]; q < colStart[col + 1]; ++q) {
    double z;
    if (!columnCrossing(tris[colTris[q]], px, py, &z)) continue;
    if (n == kMaxCross) {
      *overflow = 1;
      break;
    }
    int k = n++;
    while (k > 0 && out[k - 1] > z) {
      out[k] = out[k - 1];
      --k;
    }
    out[k] = z;
  }
  cn[g] = n;
}

// Triangles staged in shared memory per chunk, with their band-grown boxes and unit normals, so
// the 512 voxel threads of a brick read each one once from global memory instead of 512 times.
constexpr int kChunk = 64;

// MinBlocks: blocks per SM the compiler must fit (1: 94 registers, no spills; 2: 64 registers,
// about 100 bytes spilled). 2 is the default: on an H100 the 1M-triangle benchmark's kernel took
// 25.9 ms with it against 39.6 ms with 1 (the spills cost less than the lost occupancy);
// VoxelizeOptions::cudaMinBlocks = 1 picks the other so the device can compare both.
template <int MinBlocks>
__global__ void __launch_bounds__(kB* kB* kB, MinBlocks)
    narrowBandKernel(Params p, const Tri* tris, const uint32_t* colStart, const uint32_t* colTris,
                     const uint32_t* bricks, uint8_t* pool) {
  __shared__ Tri sTri[kChunk];
  __shared__ double sBox[kChunk][6];
  __shared__ double sNrm[kChunk][3];  // unit normal; 0 for a degenerate triangle (no plane cull)
  __shared__ unsigned sPar[kB * kB];  // per column: bit lk = parity of crossings below layer lk
  const uint32_t b = bricks[blockIdx.x];
  const int l = threadIdx.x;  // voxel in the brick
  const int li = l % kB, lj = (l / kB) % kB, lk = l / (kB * kB);
  const int cbx = int(b % p.bx), cby = int((b / p.bx) % p.by), cbz = int(b / (p.bx * p.by));
  const long long col = cbx + (long long)p.bx * cby;
  const int i = cbx * kB + li, j = cby * kB + lj, k = cbz * kB + lk;
  // Same expressions as the CPU loop (this file is built with --fmad=false): identical positions.
  const double pt[3] = {p.ox + p.voxel * i, p.oy + p.voxel * j, p.oz + p.voxel * k};
  // This thread's share of the parity work: column cc, triangles l / 64, l / 64 + 8, ...
  const int cc = l % (kB * kB);
  const double cx = p.ox + p.voxel * (cbx * kB + cc % kB),
               cy = p.oy + p.voxel * (cby * kB + cc / kB);
  if (l < kB * kB) sPar[l] = 0;
  const double band2 = p.band * p.band;
  double d2 = 1e300;
  const uint32_t q0 = colStart[col], q1 = colStart[col + 1];
  for (uint32_t base = q0; base < q1; base += kChunk) {
    const int nChunk = int(q1 - base < kChunk ? q1 - base : kChunk);
    __syncthreads();  // the previous chunk is done with (and sPar is initialised)
    if (l < nChunk) {
      const Tri t = tris[colTris[base + l]];
      sTri[l] = t;
      for (int a = 0; a < 3; ++a) {
        sBox[l][a] = fmin(fmin(t.a[a], t.b[a]), t.c[a]) - p.band;
        sBox[l][3 + a] = fmax(fmax(t.a[a], t.b[a]), t.c[a]) + p.band;
      }
      // The CPU loop's plane bound (prepareColumnTris): distance to the plane ≤ to the triangle.
      double n0 = (t.b[1] - t.a[1]) * (t.c[2] - t.a[2]) - (t.b[2] - t.a[2]) * (t.c[1] - t.a[1]);
      double n1 = (t.b[2] - t.a[2]) * (t.c[0] - t.a[0]) - (t.b[0] - t.a[0]) * (t.c[2] - t.a[2]);
      double n2 = (t.b[0] - t.a[0]) * (t.c[1] - t.a[1]) - (t.b[1] - t.a[1]) * (t.c[0] - t.a[0]);
      const double nl = sqrt(n0 * n0 + n1 * n1 + n2 * n2);
      if (nl > 0) {
        n0 /= nl, n1 /= nl, n2 /= nl;
      } else {
        n0 = n1 = n2 = 0;
      }
      sNrm[l][0] = n0, sNrm[l][1] = n1, sNrm[l][2] = n2;
    }
    __syncthreads();
    for (int q = 0; q < nChunk; ++q) {
      const bool inBox = pt[0] >= sBox[q][0] && pt[0] <= sBox[q][3] && pt[1] >= sBox[q][1] &&
                         pt[1] <= sBox[q][4] && pt[2] >= sBox[q][2] && pt[2] <= sBox[q][5];
      if (!inBox) continue;
      const Tri& t = sTri[q];
      const double pd = sNrm[q][0] * (pt[0] - t.a[0]) + sNrm[q][1] * (pt[1] - t.a[1]) +
                        sNrm[q][2] * (pt[2] - t.a[2]);
      if (pd * pd > band2 || pd * pd >= d2) continue;
      d2 = fmin(d2, pointTriangleDist2(pt, t));
    }
    for (int q = l / (kB * kB); q < nChunk; q += kB) {
      double zc;
      if (!columnCrossing(sTri[q], cx, cy, &zc)) continue;
      unsigned mask = 0;
#pragma unroll
      for (int m = 0; m < kB; ++m) mask |= (zc < p.oz + p.voxel * (cbz * kB + m) ? 1u : 0u) << m;
      atomicXor(&sPar[cc], mask);
    }
  }
  __syncthreads();
  const double d = fmin(sqrt(d2), p.band);
  const bool in = (sPar[li + kB * lj] >> lk) & 1u;
  pool[size_t(blockIdx.x) * (kB * kB * kB) + l] = encodeByte(in ? -d : d, p.w);
}

// Narrow band tags, one thread per brick column: an allocated brick's pool index, else the parity
// of its first voxel, from the column's crossings counted once for up to 64 layers at a time (a
// thread per brick re-read the column's triangles once per layer).
__global__ void narrowTagsKernel(Params p, const Tri* tris, const uint32_t* colStart,
                                 const uint32_t* colTris, const uint8_t* alloc,
                                 const uint32_t* poolIndex, uint32_t* table) {
  const long long col = blockIdx.x * (long long)blockDim.x + threadIdx.x;
  const long long layer = (long long)p.bx * p.by;
  if (col >= layer) return;
  const int cbx = int(col % p.bx), cby = int(col / p.bx);
  const double px = p.ox + p.voxel * (cbx * kB), py = p.oy + p.voxel * (cby * kB);
  for (int g0 = 0; g0 < p.bz; g0 += 64) {
    const int ng = p.bz - g0 < 64 ? p.bz - g0 : 64;
    unsigned long long parity = 0;  // bit m: odd number of crossings below layer g0 + m
    for (uint32_t q = colStart[col]; q < colStart[col + 1]; ++q) {
      double zc;
      if (!columnCrossing(tris[colTris[q]], px, py, &zc)) continue;
      for (int m = 0; m < ng; ++m)
        if (zc < p.oz + p.voxel * ((g0 + m) * kB)) parity ^= 1ull << m;
    }
    for (int m = 0; m < ng; ++m) {
      const long long b = col + layer * (g0 + m);
      table[b] = alloc[b] ? poolIndex[b] + 2 : uint32_t((parity >> m) & 1ull);
    }
  }
}

// Supersample: each voxel's inside fraction of its sub³ samples from the sub-column crossings.
__global__ void supersampleKernel(Params p, const uint32_t* bricks, const double* cz, const int* cn,
                                  uint8_t* pool) {
  const uint32_t b = bricks[blockIdx.x];
  const int l = threadIdx.x;  // voxel in the brick
  const int li = l % kB, lj = (l / kB) % kB, lk = l / (kB * kB);
  const int cbx = int(b % p.bx), cby = int((b / p.bx) % p.by), cbz = int(b / (p.bx * p.by));
  const long long col = cbx + (long long)p.bx * cby;
  const int side = kB * p.sub;
  int inside = 0;
  for (int sy = 0; sy < p.sub; ++sy)
    for (int sx = 0; sx < p.sub; ++sx) {
      const long long c = col * side * side + (li * p.sub + sx) + side * (lj * p.sub + sy);
      for (int sz = 0; sz < p.sub; ++sz) {
        const double z = p.oz + p.voxel * (cbz * kB + lk + subOff(sz, p.sub));
        inside += crossingsBelow(cz + c * kMaxCross, cn[c], z) & 1;
      }
    }
  const double f = inside * (1.0 / (double(p.sub) * p.sub * p.sub));
  pool[size_t(blockIdx.x) * (kB * kB * kB) + l] = encodeByte((0.5 - f) * p.voxel, p.w);
}

__global__ void uniformKernel(Params p, const uint8_t* alloc, const uint32_t* poolIndex,
                              const double* cz, const int* cn, uint32_t* table) {
  const long long b = blockIdx.x * (long long)blockDim.x + threadIdx.x;
  if (b >= (long long)p.bx * p.by * p.bz) return;
  if (alloc[b]) {
    table[b] = poolIndex[b] + 2;
    return;
  }
  const int side = kB * p.sub;
  const long long col = b % ((long long)p.bx * p.by);
  const int cbz = int(b / ((long long)p.bx * p.by));
  const long long c = col * side * side;
  const double z = p.oz + p.voxel * (cbz * kB + (p.sub > 1 ? subOff(0, p.sub) : 0.0));
  table[b] = (crossingsBelow(cz + c * kMaxCross, cn[c], z) & 1) ? 1u : 0u;
}

// --- Setup on the device (prepare() of voxelize.cpp): triangles, brick-column bins, marks ---

// vox::voxelRange, the same expression.
__device__ __forceinline__ void voxelRangeD(double a, double b, double o, double v, int n, int& lo,
                                            int& hi) {
  const double fa = ceil((a - o) / v), fb = floor((b - o) / v);
  lo = fa < 0 ? 0 : (fa > n ? n : int(fa));
  hi = fb < -1 ? -1 : (fb > n - 1 ? n - 1 : int(fb));
}

// Brick-column range (ci0, ci1, cj0, cj1) and brick-layer range (cz0, cz1) of a triangle's band
// box, as prepare() computes them; false when it is nowhere near a voxel.
__device__ __forceinline__ bool brickRange(const Params& p, const Tri& t, int r[6]) {
  double lo[3], hi[3];
  for (int k = 0; k < 3; ++k) {
    lo[k] = fmin(fmin(t.a[k], t.b[k]), t.c[k]) - p.band;
    hi[k] = fmax(fmax(t.a[k], t.b[k]), t.c[k]) + p.band;
  }
  int i0, i1, j0, j1, k0, k1;
  voxelRangeD(lo[0], hi[0], p.ox, p.voxel, p.nx, i0, i1);
  voxelRangeD(lo[1], hi[1], p.oy, p.voxel, p.ny, j0, j1);
  voxelRangeD(lo[2], hi[2], p.oz, p.voxel, p.nz, k0, k1);
  if (i1 < i0 || j1 < j0 || k1 < k0) return false;
  r[0] = i0 / kB, r[1] = i1 / kB, r[2] = j0 / kB, r[3] = j1 / kB, r[4] = k0 / kB, r[5] = k1 / kB;
  return true;
}

// One thread per triangle: its corners as a Tri, its count in every brick column it reaches, and
// the allocation mark of every brick its band box touches (a plain store: all writers write 1).
__global__ void triSetupKernel(Params p, const double* xyz, long long nv, const int* idx,
                               long long nt, Tri* tris, uint32_t* count, uint8_t* alloc8,
                               uint32_t* alloc32, int* bad) {
  const long long t = blockIdx.x * (long long)blockDim.x + threadIdx.x;
  if (t >= nt) return;
  Tri tr;
  double* corner[3] = {tr.a, tr.b, tr.c};
  for (int c = 0; c < 3; ++c) {
    const int v = idx[3 * t + c];
    if (v < 0 || v >= nv) {
      *bad = 1;
      return;
    }
    for (int k = 0; k < 3; ++k) corner[c][k] = xyz[3 * (long long)v + k];
  }
  tris[t] = tr;
  int r[6];
  if (!brickRange(p, tr, r)) return;
  for (int cj = r[2]; cj <= r[3]; ++cj)
    for (int ci = r[0]; ci <= r[1]; ++ci) {
      const long long col = ci + (long long)p.bx * cj;
      atomicAdd(count + col, 1u);
      for (int cz = r[4]; cz <= r[5]; ++cz) {
        const long long b = col + (long long)p.bx * p.by * cz;
        alloc8[b] = 1;
        alloc32[b] = 1;
      }
    }
}

// One thread per triangle: its index into every column list it belongs to. The order inside a
// list is the order the atomics come in; the results depend on it at most at a rounding tie (the
// parity is a XOR, the distance a minimum whose culls are exact bounds up to rounding, the
// supersample crossings are sorted).
__global__ void binFillKernel(Params p, const Tri* tris, long long nt, uint32_t* cursor,
                              uint32_t* colTris) {
  const long long t = blockIdx.x * (long long)blockDim.x + threadIdx.x;
  if (t >= nt) return;
  int r[6];
  if (!brickRange(p, tris[t], r)) return;
  for (int cj = r[2]; cj <= r[3]; ++cj)
    for (int ci = r[0]; ci <= r[1]; ++ci)
      colTris[atomicAdd(cursor + ci + (long long)p.bx * cj, 1u)] = uint32_t(t);
}

// The allocated bricks in brick order (their pool order).
__global__ void brickListKernel(long long nb, const uint8_t* alloc8, const uint32_t* poolIndex,
                                uint32_t* bricks) {
  const long long b = blockIdx.x * (long long)blockDim.x + threadIdx.x;
  if (b < nb && alloc8[b]) bricks[poolIndex[b]] = uint32_t(b);
}

// --- adoptBricks (voxelize.cpp) on the device ---

// One block per allocated brick, one thread per voxel: voxels beyond the grid's far faces set to 0,
// then keep[p] = 1 for a brick to keep, else 0 and tag[p] its uniform tag (all in-grid voxels 0
// or all 255), exactly adoptBricks' test.
__global__ void uniformBrickKernel(Params p, const uint32_t* bricks, uint8_t* pool, uint32_t* keep,
                                   uint32_t* tag) {
  const uint32_t pi = blockIdx.x;
  const uint32_t b = bricks[pi];
  const int l = threadIdx.x;
  const int li = l % kB, lj = (l / kB) % kB, lk = l / (kB * kB);
  const int cbx = int(b % p.bx), cby = int((b / p.bx) % p.by), cbz = int(b / (p.bx * p.by));
  const int cx = min(kB, p.nx - kB * cbx), cy = min(kB, p.ny - kB * cby),
            cz = min(kB, p.nz - kB * cbz);
  uint8_t* src = pool + size_t(pi) * (kB * kB * kB);
  const bool inGrid = li < cx && lj < cy && lk < cz;
  if (!inGrid) src[l] = 0;
  __syncthreads();
  const uint8_t first = src[0];  // voxel (0,0,0) is always in the grid
  const bool same = !inGrid || src[l] == first;
  const bool uniform = __syncthreads_and(same) && (first == 0 || first == 255);
  if (l == 0) {
    keep[pi] = uniform ? 0u : 1u;
    tag[pi] = first == 255 ? kSdfBrickInside : kSdfBrickOutside;
  }
}

// One block per allocated brick: the table entry of its brick (rank + 2 or the tag) and, for a
// kept brick, its bytes at its rank in the compacted pool.
__global__ void compactBrickKernel(const uint32_t* bricks, const uint8_t* pool,
                                   const uint32_t* keep, const uint32_t* rank, const uint32_t* tag,
                                   uint32_t* table, uint8_t* out) {
  const uint32_t pi = blockIdx.x;
  const int l = threadIdx.x;
  if (keep[pi]) {
    out[size_t(rank[pi]) * (kB * kB * kB) + l] = pool[size_t(pi) * (kB * kB * kB) + l];
    if (l == 0) table[bricks[pi]] = rank[pi] + 2;
  } else if (l == 0) {
    table[bricks[pi]] = tag[pi];
  }
}

// --- countOpenEdges (voxelize.cpp) on the device ---

// One thread per triangle: its three edges as (min << 32 | max) keys.
__global__ void edgeKeysKernel(const int* idx, long long nt, unsigned long long* keys) {
  const long long t = blockIdx.x * (long long)blockDim.x + threadIdx.x;
  if (t >= nt) return;
  for (int k = 0; k < 3; ++k) {
    unsigned long long a = uint32_t(idx[3 * t + k]), b = uint32_t(idx[3 * t + (k + 1) % 3]);
    if (a > b) {
      const unsigned long long c = a;
      a = b;
      b = c;
    }
    keys[3 * t + k] = (a << 32) | b;
  }
}

// One thread per sorted key: at the start of each run of equal keys, its length counted —
// 1: a boundary edge, > 2: non-manifold.
__global__ void edgeRunsKernel(const unsigned long long* keys, long long n,
                               unsigned long long* counts) {
  const long long i = blockIdx.x * (long long)blockDim.x + threadIdx.x;
  if (i >= n || (i > 0 && keys[i - 1] == keys[i])) return;
  long long j = i + 1;
  while (j < n && keys[j] == keys[i]) ++j;
  if (j - i == 1) atomicAdd(counts, 1ull);
  if (j - i > 2) atomicAdd(counts + 1, 1ull);
}

// The brick layout on the device, whoever prepared it.
struct DeviceLayout {
  Params p;
  size_t nb = 0, allocated = 0;
  int minBlocks = 2;  // VoxelizeOptions::cudaMinBlocks
  Buf<Tri> tris;
  Buf<uint32_t> colStart, colTris, poolIndex, bricks;
  Buf<uint8_t> alloc;
};

// The brick kernels on a prepared layout: the table and the (uncompacted) pool on the device.
void computeBricks(const DeviceLayout& L, cudasteps::Timer& timer, Buf<uint32_t>& dTable,
                   Buf<uint8_t>& dPool) {
  const Params& p = L.p;
  const size_t nb = L.nb;
  dTable = Buf<uint32_t>(nb);
  dPool = Buf<uint8_t>(L.allocated * kB * kB * kB);
  if (p.sub == 1) {
    const bool two = L.minBlocks != 1;
    if (L.allocated && two)
      narrowBandKernel<2><<<unsigned(L.allocated), kB * kB * kB>>>(
          p, L.tris.get(), L.colStart.get(), L.colTris.get(), L.bricks.get(), dPool.get());
    else if (L.allocated)
      narrowBandKernel<1><<<unsigned(L.allocated), kB * kB * kB>>>(
          p, L.tris.get(), L.colStart.get(), L.colTris.get(), L.bricks.get(), dPool.get());
    check(cudaGetLastError(), "voxelize bricks");
    timer.mark("bricks kernel");
    const size_t ncol = size_t(p.bx) * p.by;
    if (ncol)
      narrowTagsKernel<<<unsigned((ncol + 127) / 128), 128>>>(p, L.tris.get(), L.colStart.get(),
                                                              L.colTris.get(), L.alloc.get(),
                                                              L.poolIndex.get(), dTable.get());
    check(cudaGetLastError(), "voxelize tags");
    timer.mark("tags kernel");
  } else {
    const size_t side = size_t(kB) * p.sub;
    const size_t ncols = size_t(p.bx) * p.by * side * side;
    Buf<double> cz(ncols * kMaxCross);
    Buf<int> cn(ncols);
    Buf<int> overflow(1);
    check(cudaMemset(overflow.get(), 0, sizeof(int)), "cudaMemset");
    if (ncols)
      crossingsKernel<<<unsigned((ncols + 255) / 256), 256>>>(
          p, L.tris.get(), L.colStart.get(), L.colTris.get(), cz.get(), cn.get(), overflow.get());
    check(cudaGetLastError(), "voxelize crossings");
    timer.mark("crossings kernel");
    // The overflow flag is read after the last kernel (one sync): an overflowing column keeps its
    // first kMaxCross crossings, so the later kernels stay in bounds, and the result is thrown
    // away.
    if (L.allocated)
      supersampleKernel<<<unsigned(L.allocated), kB * kB * kB>>>(p, L.bricks.get(), cz.get(),
                                                                 cn.get(), dPool.get());
    check(cudaGetLastError(), "voxelize bricks");
    timer.mark("bricks kernel");
    if (nb)
      uniformKernel<<<unsigned((nb + 255) / 256), 256>>>(p, L.alloc.get(), L.poolIndex.get(),
                                                         cz.get(), cn.get(), dTable.get());
    check(cudaGetLastError(), "voxelize tags");
    check(cudaDeviceSynchronize(), "voxelize");
    timer.mark("tags kernel");
    int of = 0;
    check(cudaMemcpy(&of, overflow.get(), sizeof(int), cudaMemcpyDeviceToHost), "download");
    if (of)
      throw InternalError("voxelize on CUDA: a column crosses the surface more than " +
                          std::to_string(kMaxCross) + " times; use --backend cpu");
  }
  check(cudaDeviceSynchronize(), "voxelize");
}

// Pinned staging for the downloads, kept between calls (grown as needed): a pageable copy ran at
// a third of the link's speed, and the driver's bounce buffers first-touched the destination on
// one thread. From the staging the bytes go to their vectors on all threads (parallelCopy).
struct PinnedStaging {
  std::mutex mu;
  cuda::PinnedBuffer<char> buf;
};

PinnedStaging& pinnedStaging() {
  // Freed at exit (compute-sanitizer's leak check sees it freed): the runtime was initialised by
  // the first CUDA call, before this object, so it is torn down after it.
  static PinnedStaging s;
  return s;
}

void download(const Buf<uint32_t>& dTable, const Buf<uint8_t>& dPool, cudasteps::Timer& timer,
              std::vector<uint32_t>& table, BrickPool& pool) {
  const size_t tb = dTable.size() * sizeof(uint32_t);
  PinnedStaging& st = pinnedStaging();
  std::lock_guard<std::mutex> lock(st.mu);
  char* h = st.buf.reserve(std::max<size_t>(tb + dPool.size(), 1));
  if (tb) check(cudaMemcpy(h, dTable.get(), tb, cudaMemcpyDeviceToHost), "download");
  if (dPool.size())
    check(cudaMemcpy(h + tb, dPool.get(), dPool.size(), cudaMemcpyDeviceToHost), "download");
  timer.mark("download");
  table.resize(dTable.size());
  pool.resize(dPool.size());  // unconstructed (BrickPool): first touched by the copy
  parallelCopy(table.data(), h, tb);
  parallelCopy(pool.data(), h + tb, dPool.size());
  timer.mark("host copy");
}

// The brick kernels on a prepared layout, then the download.
void runBricks(const DeviceLayout& L, cudasteps::Timer& timer, std::vector<uint32_t>& table,
               BrickPool& pool) {
  Buf<uint32_t> dTable;
  Buf<uint8_t> dPool;
  computeBricks(L, timer, dTable, dPool);
  download(dTable, dPool, timer, table, pool);
}

// adoptBricks on the device (uniformBrickKernel, a rank scan, compactBrickKernel): dTable
// updated, dPool replaced by the kept bricks.
void compactOnDevice(const DeviceLayout& L, cudasteps::Timer& timer, Buf<uint32_t>& dTable,
                     Buf<uint8_t>& dPool) {
  const size_t n = L.allocated;
  if (n == 0) return;
  constexpr int kBV = kB * kB * kB;
  Buf<uint32_t> keep(n + 1), rank(n + 1), tag(n);
  check(cudaMemset(keep.get() + n, 0, sizeof(uint32_t)), "cudaMemset");
  uniformBrickKernel<<<unsigned(n), kBV>>>(L.p, L.bricks.get(), dPool.get(), keep.get(), tag.get());
  check(cudaGetLastError(), "voxelize uniform bricks");
  size_t tmpN = 0;
  check(cub::DeviceScan::ExclusiveSum(nullptr, tmpN, keep.get(), rank.get(), int(n + 1)), "scan");
  Buf<unsigned char> tmp(std::max<size_t>(tmpN, 1));
  check(cub::DeviceScan::ExclusiveSum(tmp.get(), tmpN, keep.get(), rank.get(), int(n + 1)), "scan");
  uint32_t kept = 0;
  check(cudaMemcpy(&kept, rank.get() + n, sizeof(uint32_t), cudaMemcpyDeviceToHost), "download");
  Buf<uint8_t> out(size_t(kept) * kBV);
  compactBrickKernel<<<unsigned(n), kBV>>>(L.bricks.get(), dPool.get(), keep.get(), rank.get(),
                                           tag.get(), dTable.get(), out.get());
  check(cudaGetLastError(), "voxelize compaction");
  dPool = std::move(out);
  timer.mark("compaction kernels");
}

// countOpenEdges on the device from the uploaded index array.
EdgeCounts openEdgesOnDevice(const Buf<int>& idx, size_t nt) {
  EdgeCounts c;
  const size_t ne = 3 * nt;
  if (ne == 0) return c;
  Buf<unsigned long long> keys(ne), sorted(ne), counts(2);
  check(cudaMemset(counts.get(), 0, 2 * sizeof(unsigned long long)), "cudaMemset");
  edgeKeysKernel<<<unsigned((nt + 255) / 256), 256>>>(idx.get(), (long long)nt, keys.get());
  check(cudaGetLastError(), "voxelize edge keys");
  size_t tmpN = 0;
  check(cub::DeviceRadixSort::SortKeys(nullptr, tmpN, keys.get(), sorted.get(), ne), "sort");
  Buf<unsigned char> tmp(std::max<size_t>(tmpN, 1));
  check(cub::DeviceRadixSort::SortKeys(tmp.get(), tmpN, keys.get(), sorted.get(), ne), "sort");
  edgeRunsKernel<<<unsigned((ne + 255) / 256), 256>>>(sorted.get(), (long long)ne, counts.get());
  check(cudaGetLastError(), "voxelize edge runs");
  unsigned long long h[2] = {0, 0};
  check(cudaMemcpy(h, counts.get(), sizeof(h), cudaMemcpyDeviceToHost), "download");
  c.boundary = size_t(h[0]);
  c.nonManifold = size_t(h[1]);
  return c;
}

}  // namespace

void voxelizeBricksDevice(const Setup& s, std::vector<uint32_t>& table, BrickPool& pool) {
  cudasteps::Timer timer;
  DeviceLayout L;
  L.p = Params{s.nx, s.ny, s.nz, s.bx, s.by, s.bz, s.sub, s.ox, s.oy, s.oz, s.voxel, s.w, s.band};
  L.nb = size_t(s.bx) * s.by * s.bz;
  L.minBlocks = s.minBlocks;
  L.allocated = s.allocated;
  std::vector<uint32_t> list;
  list.reserve(s.allocated);
  for (size_t b = 0; b < L.nb; ++b)
    if (s.alloc[b]) list.push_back(uint32_t(b));
  timer.mark("host brick list");
  L.tris = Buf<Tri>(s.tris.data(), s.tris.size());
  L.colStart = Buf<uint32_t>(s.colStart.data(), s.colStart.size());
  L.colTris = Buf<uint32_t>(s.colTris.data(), s.colTris.size());
  L.alloc = Buf<uint8_t>(s.alloc.data(), s.alloc.size());
  L.poolIndex = Buf<uint32_t>(s.poolIndex.data(), s.poolIndex.size());
  L.bricks = Buf<uint32_t>(list.data(), list.size());
  timer.mark("upload");
  runBricks(L, timer, table, pool);
  timer.finish();
}

namespace {

// voxelizeBricksDeviceMesh (compact = false) and voxelizeGridDevice (compact = true).
// The result's device buffers, kept for SdfGrid::deviceCopy (their destructors free them).
struct OwnedDeviceCopy : SdfGridDeviceCopy {
  Buf<uint32_t> tableBuf;
  Buf<uint8_t> poolBuf;
};

void deviceMesh(const Mesh& mesh, const GridSpec& spec, const VoxelizeOptions& opts,
                std::vector<uint32_t>& table, BrickPool& pool, bool compact, EdgeCounts* edges,
                std::shared_ptr<const SdfGridDeviceCopy>* device) {
  // The scalars of prepare() (voxelize.cpp): keep the two in step (PlannerGpu.Voxelize* compare).
  const int sub = opts.method == VoxelizeMethod::Supersample ? opts.supersample : 1;
  if (sub < 1 || sub > 16) throw InputError("supersample must be in 1..16", "voxelize");
  DeviceLayout L;
  Params& p = L.p;
  p.nx = spec.dims.x(), p.ny = spec.dims.y(), p.nz = spec.dims.z();
  p.bx = (p.nx + kB - 1) / kB, p.by = (p.ny + kB - 1) / kB, p.bz = (p.nz + kB - 1) / kB;
  p.sub = sub;
  p.ox = spec.origin.x(), p.oy = spec.origin.y(), p.oz = spec.origin.z();
  p.voxel = spec.voxel;
  p.w = spec.rampHalfWidth();
  p.band = std::max(p.w, spec.voxel);
  const size_t ncol = size_t(p.bx) * p.by;
  L.nb = ncol * p.bz;
  L.minBlocks = opts.cudaMinBlocks;
  const size_t nt = mesh.triangles.size(), nv = mesh.vertices.size();
  static_assert(sizeof(Vec3d) == 3 * sizeof(double) && sizeof(mesh.triangles[0]) == 3 * sizeof(int),
                "Eigen vectors are packed");
  if (L.nb >= size_t(UINT32_MAX) || nt >= size_t(UINT32_MAX))
    throw ResourceError("voxelize on CUDA: grid or mesh beyond 32-bit indices; use --backend cpu");

  cudasteps::Timer timer;
  Buf<double> xyz(mesh.vertices.empty() ? nullptr : mesh.vertices[0].data(), 3 * nv);
  Buf<int> idx(mesh.triangles.empty() ? nullptr : mesh.triangles[0].data(), 3 * nt);
  timer.mark("upload mesh");
  if (edges) {
    *edges = openEdgesOnDevice(idx, nt);
    timer.mark("closed-mesh check");
    if (edges->boundary || edges->nonManifold) return;  // the caller reports it
  }
  L.tris = Buf<Tri>(nt);
  Buf<uint32_t> count(ncol + 1), alloc32(L.nb + 1);
  L.alloc = Buf<uint8_t>(L.nb);
  Buf<int> bad(1);
  check(cudaMemset(count.get(), 0, count.size() * sizeof(uint32_t)), "cudaMemset");
  check(cudaMemset(alloc32.get(), 0, alloc32.size() * sizeof(uint32_t)), "cudaMemset");
  if (L.nb) check(cudaMemset(L.alloc.get(), 0, L.nb), "cudaMemset");
  check(cudaMemset(bad.get(), 0, sizeof(int)), "cudaMemset");
  if (nt)
    triSetupKernel<<<unsigned((nt + 255) / 256), 256>>>(p, xyz.get(), (long long)nv, idx.get(),
                                                        (long long)nt, L.tris.get(), count.get(),
                                                        L.alloc.get(), alloc32.get(), bad.get());
  check(cudaGetLastError(), "voxelize setup");
  // Column offsets and pool ranks: exclusive prefix sums over ncol + 1 and nb + 1 entries (the
  // last entry, 0, gives the totals).
  L.colStart = Buf<uint32_t>(ncol + 1);
  L.poolIndex = Buf<uint32_t>(L.nb + 1);
  size_t tmpA = 0, tmpB = 0;
  check(cub::DeviceScan::ExclusiveSum(nullptr, tmpA, count.get(), L.colStart.get(), int(ncol + 1)),
        "scan");
  check(
      cub::DeviceScan::ExclusiveSum(nullptr, tmpB, alloc32.get(), L.poolIndex.get(), int(L.nb + 1)),
      "scan");
  Buf<unsigned char> tmp(std::max<size_t>(std::max(tmpA, tmpB), 1));
  size_t tmpN = tmp.size();
  check(
      cub::DeviceScan::ExclusiveSum(tmp.get(), tmpN, count.get(), L.colStart.get(), int(ncol + 1)),
      "scan");
  tmpN = tmp.size();
  check(cub::DeviceScan::ExclusiveSum(tmp.get(), tmpN, alloc32.get(), L.poolIndex.get(),
                                      int(L.nb + 1)),
        "scan");
  uint32_t totals[2] = {0, 0};
  int badIndex = 0;
  check(cudaMemcpy(&totals[0], L.colStart.get() + ncol, sizeof(uint32_t), cudaMemcpyDeviceToHost),
        "download");
  check(cudaMemcpy(&totals[1], L.poolIndex.get() + L.nb, sizeof(uint32_t), cudaMemcpyDeviceToHost),
        "download");
  check(cudaMemcpy(&badIndex, bad.get(), sizeof(int), cudaMemcpyDeviceToHost), "download");
  if (badIndex)
    throw InputError("a triangle refers to a vertex the mesh does not have", "voxelize");
  timer.mark("setup kernels");
  L.allocated = totals[1];
  L.colTris = Buf<uint32_t>(totals[0]);
  L.bricks = Buf<uint32_t>(L.allocated);
  // count is done with: it becomes the fill cursor, starting at each column's offset.
  check(cudaMemcpy(count.get(), L.colStart.get(), (ncol + 1) * sizeof(uint32_t),
                   cudaMemcpyDeviceToDevice),
        "copy");
  if (nt)
    binFillKernel<<<unsigned((nt + 255) / 256), 256>>>(p, L.tris.get(), (long long)nt, count.get(),
                                                       L.colTris.get());
  check(cudaGetLastError(), "voxelize bins");
  if (L.nb)
    brickListKernel<<<unsigned((L.nb + 255) / 256), 256>>>((long long)L.nb, L.alloc.get(),
                                                           L.poolIndex.get(), L.bricks.get());
  check(cudaGetLastError(), "voxelize brick list");
  timer.mark("bins kernels");
  Buf<uint32_t> dTable;
  Buf<uint8_t> dPool;
  computeBricks(L, timer, dTable, dPool);
  if (compact) compactOnDevice(L, timer, dTable, dPool);
  if (opts.hostCopy || !device) download(dTable, dPool, timer, table, pool);
  if (device) {
    auto own = std::make_shared<OwnedDeviceCopy>();
    own->tableBuf = std::move(dTable);
    own->poolBuf = std::move(dPool);
    own->table = own->tableBuf.get(), own->tableEntries = own->tableBuf.size();
    own->pool = own->poolBuf.get(), own->poolBytes = own->poolBuf.size();
    *device = std::move(own);
  }
  timer.finish();
}

}  // namespace

void voxelizeBricksDeviceMesh(const Mesh& mesh, const GridSpec& spec, const VoxelizeOptions& opts,
                              std::vector<uint32_t>& table, BrickPool& pool) {
  deviceMesh(mesh, spec, opts, table, pool, false, nullptr, nullptr);
}

void voxelizeGridDevice(const Mesh& mesh, const GridSpec& spec, const VoxelizeOptions& opts,
                        std::vector<uint32_t>& table, BrickPool& pool, EdgeCounts* edges,
                        std::shared_ptr<const SdfGridDeviceCopy>* device) {
  deviceMesh(mesh, spec, opts, table, pool, true, edges, device);
}

}  // namespace voxcam::vox
