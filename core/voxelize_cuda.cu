// CUDA twin of the CPU brick loop of voxelize.cpp: the same vox:: element math, the same triangle
// bins and allocation marks (prepared on the host), so both produce the same bytes.
//   1. one thread per (sub-)column: its sorted crossings (at most kMaxCross);
//   2. one block per allocated brick, one thread per voxel: min distance over the column's
//      triangles (narrow band) or the inside fraction of its sub-samples (supersample);
//   3. one thread per other brick: uniform tag by the parity of its first voxel.
#include <cuda_runtime.h>

#include <string>

#include "core/errors.h"
#include "core/voxelize_setup.h"

namespace voxcam::vox {

namespace {

constexpr int kB = 8;
constexpr int kMaxCross = 32;

void check(cudaError_t e, const char* what) {
  if (e == cudaSuccess) return;
  if (e == cudaErrorMemoryAllocation) throw ResourceError(std::string(what) + ": out of GPU memory");
  throw InternalError(std::string(what) + ": " + cudaGetErrorString(e));
}

template <typename T>
struct Buf {
  T* d = nullptr;
  size_t n = 0;
  explicit Buf(size_t count) : n(count) {
    if (n) check(cudaMalloc(&d, n * sizeof(T)), "cudaMalloc");
  }
  Buf(const T* h, size_t count) : Buf(count) {
    if (n) check(cudaMemcpy(d, h, n * sizeof(T), cudaMemcpyHostToDevice), "upload");
  }
  ~Buf() {
    if (d) cudaFree(d);
  }
  Buf(const Buf&) = delete;
  Buf& operator=(const Buf&) = delete;
};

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

// Triangles staged in shared memory per chunk, with their band-grown boxes, so the 512 voxel
// threads of a brick read each one once from global memory instead of 512 times.
constexpr int kChunk = 64;

__global__ void brickKernel(Params p, const Tri* tris, const uint32_t* colStart,
                            const uint32_t* colTris, const uint32_t* bricks, const double* cz,
                            const int* cn, uint8_t* pool) {
  __shared__ Tri sTri[kChunk];
  __shared__ double sBox[kChunk][6];
  const uint32_t b = bricks[blockIdx.x];
  const int l = threadIdx.x;  // voxel in the brick
  const int li = l % kB, lj = (l / kB) % kB, lk = l / (kB * kB);
  const int cbx = int(b % p.bx), cby = int((b / p.bx) % p.by), cbz = int(b / (p.bx * p.by));
  const long long col = cbx + (long long)p.bx * cby;
  const int side = kB * p.sub;
  const int i = cbx * kB + li, j = cby * kB + lj, k = cbz * kB + lk;
  uint8_t byte;
  if (p.sub == 1) {
    const double pt[3] = {p.ox + p.voxel * i, p.oy + p.voxel * j, p.oz + p.voxel * k};
    double d2 = 1e300;
    const uint32_t q0 = colStart[col], q1 = colStart[col + 1];
    for (uint32_t base = q0; base < q1; base += kChunk) {
      const int nChunk = int(q1 - base < kChunk ? q1 - base : kChunk);
      __syncthreads();  // the previous chunk is done with
      if (l < nChunk) {
        const Tri t = tris[colTris[base + l]];
        sTri[l] = t;
        for (int a = 0; a < 3; ++a) {
          sBox[l][a] = fmin(fmin(t.a[a], t.b[a]), t.c[a]) - p.band;
          sBox[l][3 + a] = fmax(fmax(t.a[a], t.b[a]), t.c[a]) + p.band;
        }
      }
      __syncthreads();
      for (int q = 0; q < nChunk; ++q) {
        const bool inBox = pt[0] >= sBox[q][0] && pt[0] <= sBox[q][3] && pt[1] >= sBox[q][1] &&
                           pt[1] <= sBox[q][4] && pt[2] >= sBox[q][2] && pt[2] <= sBox[q][5];
        if (inBox) d2 = fmin(d2, pointTriangleDist2(pt, sTri[q]));
      }
    }
    const long long c = col * side * side + li + side * lj;
    const double d = fmin(sqrt(d2), p.band);
    const bool in = crossingsBelow(cz + c * kMaxCross, cn[c], pt[2]) & 1;
    byte = encodeByte(in ? -d : d, p.w);
  } else {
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
    byte = encodeByte((0.5 - f) * p.voxel, p.w);
  }
  pool[size_t(blockIdx.x) * (kB * kB * kB) + l] = byte;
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

}  // namespace

void voxelizeBricksDevice(const Setup& s, std::vector<uint32_t>& table, std::vector<uint8_t>& pool) {
  Params p{s.nx, s.ny, s.nz, s.bx, s.by, s.bz, s.sub, s.ox, s.oy, s.oz, s.voxel, s.w, s.band};
  const size_t nb = size_t(s.bx) * s.by * s.bz;
  const size_t side = size_t(kB) * s.sub;
  const size_t ncols = size_t(s.bx) * s.by * side * side;
  Buf<Tri> tris(s.tris.data(), s.tris.size());
  Buf<uint32_t> colStart(s.colStart.data(), s.colStart.size());
  Buf<uint32_t> colTris(s.colTris.data(), s.colTris.size());
  Buf<uint8_t> alloc(s.alloc.data(), s.alloc.size());
  Buf<uint32_t> poolIndex(s.poolIndex.data(), s.poolIndex.size());
  std::vector<uint32_t> list;
  list.reserve(s.allocated);
  for (size_t b = 0; b < nb; ++b)
    if (s.alloc[b]) list.push_back(uint32_t(b));
  Buf<uint32_t> bricks(list.data(), list.size());
  Buf<double> cz(ncols * kMaxCross);
  Buf<int> cn(ncols);
  Buf<int> overflow(1);
  check(cudaMemset(overflow.d, 0, sizeof(int)), "cudaMemset");
  Buf<uint32_t> dTable(nb);
  Buf<uint8_t> dPool(s.allocated * kB * kB * kB);
  if (ncols)
    crossingsKernel<<<unsigned((ncols + 255) / 256), 256>>>(p, tris.d, colStart.d, colTris.d, cz.d,
                                                           cn.d, overflow.d);
  check(cudaGetLastError(), "voxelize crossings");
  // The overflow flag is read after the last kernel (one sync): an overflowing column keeps its
  // first kMaxCross crossings, so the later kernels stay in bounds, and the result is thrown away.
  if (!list.empty())
    brickKernel<<<unsigned(list.size()), kB * kB * kB>>>(p, tris.d, colStart.d, colTris.d, bricks.d,
                                                          cz.d, cn.d, dPool.d);
  check(cudaGetLastError(), "voxelize bricks");
  if (nb) uniformKernel<<<unsigned((nb + 255) / 256), 256>>>(p, alloc.d, poolIndex.d, cz.d, cn.d, dTable.d);
  check(cudaGetLastError(), "voxelize tags");
  check(cudaDeviceSynchronize(), "voxelize");
  int of = 0;
  check(cudaMemcpy(&of, overflow.d, sizeof(int), cudaMemcpyDeviceToHost), "download");
  if (of)
    throw InternalError("voxelize on CUDA: a column crosses the surface more than " +
                        std::to_string(kMaxCross) + " times; use --backend cpu");
  table.resize(nb);
  pool.resize(dPool.n);
  if (nb) check(cudaMemcpy(table.data(), dTable.d, nb * sizeof(uint32_t), cudaMemcpyDeviceToHost), "download");
  if (dPool.n) check(cudaMemcpy(pool.data(), dPool.d, dPool.n, cudaMemcpyDeviceToHost), "download");
}

}  // namespace voxcam::vox
