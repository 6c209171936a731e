// CUDA backend of material removal: the same element math as removal_cpu.cpp (removal_impl.h),
// with the grid resident on the device between batches (brick table, byte pool and attribution
// pool); the host Stock is brought up to date by download() (RemovalBackend::sync).
//
// Per batch: (K1) one block per primitive tests the bricks in its reach at their centres and
// appends (brick, primitive, full) keys; the keys are sorted (thrust), so each brick sees its
// primitives in program order; (K2) the first key of every brick allocates uniform-inside bricks
// from a pre-sized device pool with an atomic counter (a full cut just tags it outside); when the
// pool runs out the host grows it and re-runs K2, which is idempotent; new slots are filled with
// 255; (K3) one block of 512 threads per brick, a thread per voxel, applies the brick's primitives
// in order. Freed bricks' slots are not recycled until sync() (the pool has headroom instead).
// That is the session 2 pipeline ("v0", kept behind VOXCAM_SIM_CUDA_V0=1 for back-to-back
// timing). The default pipeline ("v1", applyFast) does the same work with two host
// synchronisations per batch instead of about ten, no allocation per batch, and less work per
// pair:
//   * primitives and results go through pinned buffers on one stream; the key buffer is sized
//     from the previous batches (re-run of K1 when it overflows) instead of a host pass over
//     every primitive's brick range; one read-back of {pair count, next slot} after K1, and the
//     pool is grown before K2 so that K2 cannot run out (room for the batch's distinct
//     uniform-inside bricks, which K1 counts with a per-brick epoch);
//   * cub radix sort over the key bits actually used, with a persistent temporary buffer;
//   * K2 also lists the group starts (atomic, any order: groups are independent), so no scan;
//     fresh slots are filled by K3 in registers (slot >= the first slot of the batch);
//   * K3 is persistent (blocks take groups from an atomic counter), 256 threads per brick, one
//     warp per 4x4x4 sub-block, two voxels per thread held in registers across the brick's
//     primitives; per primitive and sub-block the warp first tests the sub-block centre exactly as
//     the CPU does (removal_cpu.cpp: skip / clear / voxel loop, same arithmetic, so the same
//     decisions and bytes), then, for ball ends, the CPU's division-free "can this byte drop"
//     test per voxel before the exact swept distance.
// Sync (v1, downloadForCompact): the cut kernel marks the slots it writes; a warp per brick
// classifies every allocated brick as Stock::compact does and lists the kept slots the host
// lacks, which alone come down (packed, through pinned chunks, scattered on the host while the
// next chunk copies); the host frees by the device's verdicts and moves the kept new bricks into
// freed slots (removal.cpp). The upload copies no attribution that is all kNoMove (a memset
// makes it).
// __launch_bounds__ matches the block size launched (the session 3 cull failed to launch on an
// H200 for want of it), and every launch is checked.
#include <cuda_runtime.h>
#include <thrust/device_ptr.h>
#include <thrust/execution_policy.h>
#include <thrust/scan.h>
#include <thrust/sort.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <cub/device/device_radix_sort.cuh>
#include <stdexcept>
#include <string>
#include <vector>

#include "simulator/removal_cuda.h"

namespace voxcam::simulator::detail {

namespace {

// Thrown as std::runtime_error here (core/errors.h pulls in Eigen-free but C++20 code); the host
// glue in removal.cpp turns it into a ResourceError.
void check(cudaError_t e, const char* what) {
  if (e != cudaSuccess)
    throw std::runtime_error(std::string("CUDA ") + what + ": " + cudaGetErrorString(e));
}

template <typename T>
T* deviceAlloc(size_t n, const char* what) {
  void* p = nullptr;
  check(cudaMalloc(&p, std::max<size_t>(n, 1) * sizeof(T)), what);
  return static_cast<T*>(p);
}

// Device counters of one batch, read back in one copy.
struct Ctl {
  uint32_t count;     // K1: pairs found (may exceed the key capacity: re-run)
  uint32_t next;      // next free pool slot
  uint32_t overflow;  // an allocation did not fit (cannot happen in v1: checked anyway)
  uint32_t groups;    // K2: bricks with pairs
  uint32_t work;      // K3: next group to take
  uint32_t fresh;     // K1 (v1): distinct uniform-inside bricks with pairs (K2 allocates at most
                      // that many slots)
  uint32_t pad[2];
};

constexpr int kS = kB / 2;         // sub-block edge (voxels), as in removal_cpu.cpp
constexpr int kCutThreads = 256;   // K3 (v1) block: 8 warps = 8 sub-blocks, 2 voxels per thread

void checkLaunch(const char* what) {
  const cudaError_t e = cudaGetLastError();
  if (e != cudaSuccess)
    throw std::runtime_error(std::string("CUDA ") + what + " launch failed: " +
                             cudaGetErrorString(e));
}

struct DeviceState {
  uint32_t* table;
  uint8_t* pool;
  uint32_t* moves;
  uint8_t* dirty;     // per slot: the cut kernel (v1) wrote it (sync downloads only those)
  uint32_t* next;     // next free pool slot
  uint32_t* overflow; // set when an allocation did not fit
  uint32_t capacity;  // pool slots
};

__global__ void pairsKernel(StockView g, const ToolShape* tools, const CutPrimitive* prims, int n,
                            double mlo0, double mlo1, double mlo2, double mhi0, double mhi1,
                            double mhi2, double mr, double lo, double hi, double tolB,
                            unsigned long long* keys, unsigned int* count,
                            unsigned int capacity, unsigned int* epochs, unsigned int epoch,
                            unsigned int* fresh) {
  const int p = blockIdx.x;
  if (p >= n) return;
  const CutPrimitive c = prims[p];
  const ToolShape s = tools[c.tool];
  const double mlo[3] = {mlo0, mlo1, mlo2}, mhi[3] = {mhi0, mhi1, mhi2};
  const BrickRange r = primBricks(g, s, c, mlo, mhi, mr);
  if (r.empty()) return;
  const int ni = r.i1 - r.i0 + 1, nj = r.j1 - r.j0 + 1, nk = r.k1 - r.k0 + 1;
  const int total = ni * nj * nk;
  const double v = g.voxel;
  for (int q = threadIdx.x; q < total; q += blockDim.x) {
    const int bi = r.i0 + q % ni, bj = r.j0 + (q / ni) % nj, bk = r.k0 + q / (ni * nj);
    const int b = bi + g.bx * (bj + g.by * bk);
    const uint32_t t = g.table[b];
    if (t == kTagOutside) continue;
    const double x = g.ox + v * (bi * kB + 0.5 * (kB - 1));
    const double y = g.oy + v * (bj * kB + 0.5 * (kB - 1));
    const double z = g.oz + v * (bk * kB + 0.5 * (kB - 1));
    double dc, dsh;
    const double d = sweptDistance(s, c, c.ca, c.sa, x, y, z, lo, hi, tolB, &dc, &dsh);
    if (d >= hi) continue;
    // (v1) Count each uniform-inside brick once per batch (epochs[b] = the batch's number): the
    // pool must have room for that many new slots, not one per pair (a 64k batch has millions
    // of pairs, which grew the pool to gigabytes). A re-run of K1 counts nothing twice.
    if (epochs && t == kTagInside && atomicExch(&epochs[b], epoch) != epoch) atomicAdd(fresh, 1u);
    const unsigned int slot = atomicAdd(count, 1u);
    if (slot < capacity)
      keys[slot] = ((unsigned long long)b << 32) | ((unsigned long long)p << 1) |
                   (d <= lo ? 1ull : 0ull);
  }
}

__device__ void flagAt(PrimResult* res, int p, uint32_t flags, double x, double y, double z) {
  if (!flags) return;
  const uint32_t old = atomicOr(&res[p].flags, flags);
  if (!(old & kFlagChanged)) {
    res[p].at[0] = float(x);
    res[p].at[1] = float(y);
    res[p].at[2] = float(z);
  }
}

__global__ void allocKernel(StockView g, const ToolShape* tools, const CutPrimitive* prims,
                            const unsigned long long* keys, int n, uint32_t* next,
                            uint32_t* overflow, uint32_t capacity, double lo, double hi,
                            double tolB, PrimResult* res) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= n) return;
  const unsigned long long k = keys[i];
  const int b = int(k >> 32);
  if (i > 0 && int(keys[i - 1] >> 32) == b) return;
  if (g.table[b] != kTagInside) return;
  const int p = int((k >> 1) & 0x7fffffffu);
  if (k & 1) {
    // Fully inside the tool at its first cut.
    g.table[b] = kTagOutside;
    const CutPrimitive c = prims[p];
    const double v = g.voxel;
    const int bi = b % g.bx, bj = (b / g.bx) % g.by, bk = b / (g.bx * g.by);
    const double x = g.ox + v * (bi * kB + 0.5 * (kB - 1));
    const double y = g.oy + v * (bj * kB + 0.5 * (kB - 1));
    const double z = g.oz + v * (bk * kB + 0.5 * (kB - 1));
    double dc, dsh;
    sweptDistance(tools[c.tool], c, c.ca, c.sa, x, y, z, lo, hi, tolB, &dc, &dsh);
    flagAt(res, p, kFlagChanged | ((dsh <= lo && dsh < dc) ? kFlagShank : 0u), x, y, z);
    return;
  }
  const uint32_t slot = atomicAdd(next, 1u);
  if (slot >= capacity) {
    *overflow = 1;
    return;
  }
  g.table[b] = slot + 2;
}

__global__ void fillKernel(uint8_t* pool, uint32_t* moves, size_t first, size_t count) {
  const size_t i = size_t(blockIdx.x) * blockDim.x + threadIdx.x;
  if (i >= count) return;
  pool[first + i] = 255;
  moves[first + i] = kNoMove;
}

__global__ void startFlagsKernel(const unsigned long long* keys, int n, int* flags) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= n) return;
  flags[i] = (i == 0 || (keys[i] >> 32) != (keys[i - 1] >> 32)) ? 1 : 0;
}

__global__ void startScatterKernel(const int* flags, const int* pos, int n, int* starts) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= n) return;
  if (flags[i]) starts[pos[i]] = i;
  if (i == n - 1) starts[pos[i] + flags[i]] = n;
}

__global__ void cutKernel(StockView g, const ToolShape* tools, const CutPrimitive* prims,
                          const unsigned long long* keys, const int* starts, double tolV,
                          PrimResult* res) {
  const int gi = blockIdx.x;
  const int i0 = starts[gi], i1 = starts[gi + 1];
  const int b = int(keys[i0] >> 32);
  const uint32_t t = g.table[b];
  if (t < 2) return;
  const uint32_t slot = t - 2;
  const int l = threadIdx.x;  // voxel in the brick, x fastest
  const int li = l % kB, lj = (l / kB) % kB, lk = l / (kB * kB);
  const int bi = b % g.bx, bj = (b / g.bx) % g.by, bk = b / (g.bx * g.by);
  const double v = g.voxel;
  for (int q = i0; q < i1; ++q) {
    const unsigned long long k = keys[q];
    const int p = int((k >> 1) & 0x7fffffffu);
    const CutPrimitive c = prims[p];
    if (k & 1) {
      const size_t idx = size_t(slot) * kBV + l;
      const uint8_t old = g.pool[idx];
      if (old >= kFindingBytes) {
        const double x = g.ox + v * (bi * kB + li), y = g.oy + v * (bj * kB + lj),
                     z = g.oz + v * (bk * kB + lk);
        flagAt(res, p, kFlagChanged, x, y, z);
      }
      if (old) {
        g.pool[idx] = 0;
        g.moves[idx] = c.move;
      }
      break;  // uniform across the block: the same key for every thread
    }
    float at[3];
    const uint32_t f = cutBrickVoxel(g, tools[c.tool], c, c.ca, c.sa, slot, li, lj, lk, bi * kB,
                                     bj * kB, bk * kB, tolV, at);
    if (f) flagAt(res, p, f, at[0], at[1], at[2]);
  }
}


// ---- v1 kernels -------------------------------------------------------------------------------

// K2 (v1): allocation as allocKernel (the pool was grown beforehand so it fits) and the list of
// group starts, in any order.
__global__ void allocGroupsKernel(StockView g, const ToolShape* tools, const CutPrimitive* prims,
                                  const unsigned long long* keys, int n, Ctl* ctl,
                                  uint32_t capacity, double lo, double hi, double tolB,
                                  PrimResult* res, int* starts) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= n) return;
  const unsigned long long k = keys[i];
  const int b = int(k >> 32);
  if (i > 0 && int(keys[i - 1] >> 32) == b) return;
  starts[atomicAdd(&ctl->groups, 1u)] = i;
  if (g.table[b] != kTagInside) return;
  const int p = int((k >> 1) & 0x7fffffffu);
  if (k & 1) {
    // Fully inside the tool at its first cut.
    g.table[b] = kTagOutside;
    const CutPrimitive c = prims[p];
    const double v = g.voxel;
    const int bi = b % g.bx, bj = (b / g.bx) % g.by, bk = b / (g.bx * g.by);
    const double x = g.ox + v * (bi * kB + 0.5 * (kB - 1));
    const double y = g.oy + v * (bj * kB + 0.5 * (kB - 1));
    const double z = g.oz + v * (bk * kB + 0.5 * (kB - 1));
    double dc, dsh;
    sweptDistance(tools[c.tool], c, c.ca, c.sa, x, y, z, lo, hi, tolB, &dc, &dsh);
    flagAt(res, p, kFlagChanged | ((dsh <= lo && dsh < dc) ? kFlagShank : 0u), x, y, z);
    return;
  }
  const uint32_t slot = atomicAdd(&ctl->next, 1u);
  if (slot >= capacity) {
    ctl->overflow = 1;
    return;
  }
  g.table[b] = slot + 2;
}

// The CPU's ball-end filter (removal_cpu.cpp ballRowBad + the AVX2 step (1)): false only when the
// byte `old` cannot go down under this primitive; true means "evaluate exactly". Conservative by
// 1e-6 voxel, so skipping never changes a byte.
__device__ __forceinline__ bool ballMayDrop(const ToolShape& s, const CutPrimitive& c, double w,
                                            double voxel, double x, double y, double z,
                                            uint8_t old) {
  const double dx = c.p1[0] - c.p0[0], dy = c.p1[1] - c.p0[1], dz = c.p1[2] - c.p0[2];
  const double vv = dx * dx + dy * dy + dz * dz;
  if (!(vv > 0)) return true;
  double p[3];
  toMachine(c.axis, c.ca, c.sa, x, y, z, p);
  const double qx = p[0] - c.p0[0], qy = p[1] - c.p0[1], qz = p[2] - c.p0[2];
  const double zlow = dmin(0.0, dz), R = s.r2, hi = w;
  const double rz = qz - R;
  const bool capsule = s.ball == 2 ? rz <= zlow : qz - zlow - R <= -hi;
  const double shankBottom = shankOrNeckBottom(s);
  if (!capsule || qz - zlow - shankBottom > -hi) return true;  // general path decides
  double t = (qx * dx + qy * dy + rz * dz) * (1.0 / vv);
  t = dmin(dmax(t, 0.0), 1.0);
  const double ex = qx - t * dx, ey = qy - t * dy, ez = rz - t * dz;
  const double s2 = ex * ex + ey * ey + ez * ez;
  double th = double(old) * (w / 128.0) + (R - 128.5 * w / 128.0 + 1e-6 * voxel);
  th = dmax(th, 0.0);
  return s2 < th * th;
}

// K3 (v1): persistent; a block takes a brick (group), keeps its 512 voxels in registers (two per
// thread, warp = 4x4x4 sub-block) and applies the brick's primitives in program order with the
// CPU's sub-block decisions.
__global__ void __launch_bounds__(kCutThreads)
    cutKernelFast(StockView g, const ToolShape* tools, const CutPrimitive* prims,
                  const unsigned long long* keys, int np, const int* starts, Ctl* ctl,
                  uint32_t freshFrom, double lo, double lo4, double hi4, double tolB,
                  double tolV, PrimResult* res, uint8_t* dirtySlots) {
  __shared__ int sGroup;
  const int warp = int(threadIdx.x) >> 5, lane = int(threadIdx.x) & 31;
  const int si = (warp & 1) * kS, sj = ((warp >> 1) & 1) * kS, sk = (warp >> 2) * kS;
  const int groups = int(ctl->groups);
  const double v = g.voxel, w = g.w;
  for (;;) {
    if (threadIdx.x == 0) sGroup = int(atomicAdd(&ctl->work, 1u));
    __syncthreads();
    const int gi = sGroup;
    __syncthreads();
    if (gi >= groups) return;
    const int i0 = starts[gi];
    const int b = int(keys[i0] >> 32);
    const uint32_t t = g.table[b];
    if (t < 2) continue;  // uniform: every thread reads the same entry
    const uint32_t slot = t - 2;
    const bool fresh = slot >= freshFrom;
    const int bi = b % g.bx, bj = (b / g.bx) % g.by, bk = b / (g.bx * g.by);
    // Two voxels per thread, in scalars (a register array indexed in a loop that is not
    // unrolled goes to local memory): e = 0 is voxel `lane` of the sub-block, e = 1 `lane + 32`.
    const int li0 = si + (lane & 3), lj0 = sj + ((lane >> 2) & 3), lk0 = sk + (lane >> 4);
    const size_t idx0 = size_t(slot) * kBV + li0 + kB * (lj0 + kB * lk0);
    const size_t idx1 = idx0 + 2 * kB * kB;  // lk + 2
    const bool inXY = bi * kB + li0 < g.nx && bj * kB + lj0 < g.ny;
    const bool inb0 = inXY && bk * kB + lk0 < g.nz, inb1 = inXY && bk * kB + lk0 + 2 < g.nz;
    uint8_t cur0 = fresh ? uint8_t(255) : g.pool[idx0];
    uint8_t cur1 = fresh ? uint8_t(255) : g.pool[idx1];
    uint32_t mv0 = fresh ? kNoMove : g.moves[idx0];
    uint32_t mv1 = fresh ? kNoMove : g.moves[idx1];
    bool dirty = fresh;
    // Sub-block centre and the voxel positions.
    const double cx = g.ox + v * (bi * kB + si + 0.5 * (kS - 1));
    const double cy = g.oy + v * (bj * kB + sj + 0.5 * (kS - 1));
    const double cz = g.oz + v * (bk * kB + sk + 0.5 * (kS - 1));
    for (int q = i0; q < np; ++q) {
      const unsigned long long k = keys[q];
      if (int(k >> 32) != b) break;
      const int p = int((k >> 1) & 0x7fffffffu);
      const CutPrimitive& c = prims[p];
      const ToolShape& s = tools[c.tool];
      if (k & 1) {
        // The whole brick is inside the tool (block-uniform branch).
        // As the CPU: any of the brick's 512 bytes at kFindingBytes or more.
        const int any = __syncthreads_or(cur0 >= kFindingBytes || cur1 >= kFindingBytes);
        if (any && threadIdx.x == 0) {
          const double x = g.ox + v * (bi * kB + 0.5 * (kB - 1));
          const double y = g.oy + v * (bj * kB + 0.5 * (kB - 1));
          const double z = g.oz + v * (bk * kB + 0.5 * (kB - 1));
          double dc, dsh;
          sweptDistance(s, c, c.ca, c.sa, x, y, z, lo, -lo + tolB, tolB, &dc, &dsh);
          flagAt(res, p, kFlagChanged | ((dsh <= lo && dsh < dc) ? kFlagShank : 0u), x, y, z);
        }
        if (cur0) mv0 = c.move;
        if (cur1) mv1 = c.move;
        dirty = dirty || cur0 || cur1;
        cur0 = cur1 = 0;
        break;  // nothing left for later primitives
      }
      // Warp = sub-block; all-air sub-blocks stay air whatever the decision.
      const bool live0 = inb0 && cur0, live1 = inb1 && cur1;
      if (!__any_sync(0xffffffffu, live0 || live1)) continue;
      double dc, dsh;
      const double d = sweptDistance(s, c, c.ca, c.sa, cx, cy, cz, lo4, hi4, tolB, &dc, &dsh);
      if (d >= hi4) continue;
      if (d <= lo4) {
        const bool hit = (live0 && cur0 >= kFindingBytes) || (live1 && cur1 >= kFindingBytes);
        if (live0) {
          cur0 = 0;
          mv0 = c.move;
        }
        if (live1) {
          cur1 = 0;
          mv1 = c.move;
        }
        dirty = dirty || live0 || live1;
        if (__any_sync(0xffffffffu, hit) && lane == 0)
          flagAt(res, p, kFlagChanged | ((dsh <= lo4 && dsh < dc) ? kFlagShank : 0u), cx, cy,
                 cz);
        continue;
      }
      // The voxels: one evaluation site in the code for both (registers), selected by e.
#pragma unroll 1
      for (int e = 0; e < 2; ++e) {
        if (!(e ? live1 : live0)) continue;
        const uint8_t old = e ? cur1 : cur0;
        const double x = g.ox + v * (bi * kB + li0);
        const double y = g.oy + v * (bj * kB + lj0);
        const double z = g.oz + v * (bk * kB + lk0 + 2 * e);
        if (s.ball && !ballMayDrop(s, c, w, v, x, y, z, old)) continue;
        double vc, vs;
        const double dv = sweptDistance(s, c, c.ca, c.sa, x, y, z, -w, w, tolV, &vc, &vs);
        const uint8_t nv = encodeCut(dv, w);
        if (nv >= old) continue;
        uint32_t f = 0;
        if (int(old) - int(nv) >= kFindingBytes) {
          f = kFlagChanged;
          if (vs < vc && int(old) - int(encodeCut(vs, w)) >= kFindingBytes) f |= kFlagShank;
        }
        if (e) {
          cur1 = nv;
          mv1 = c.move;
        } else {
          cur0 = nv;
          mv0 = c.move;
        }
        dirty = true;
        if (f) flagAt(res, p, f, x, y, z);
      }
    }
    if (dirty) {
      g.pool[idx0] = cur0;
      g.pool[idx1] = cur1;
      g.moves[idx0] = mv0;
      g.moves[idx1] = mv1;
      dirtySlots[slot] = 1;  // the same value from every writer
    }
  }
}

// Collision check (collision_impl.h): block (x = primitive, y = chunk) walks the voxels of the
// primitive's check bricks; the same checkVoxel as the CPU loop, merged with order-independent
// atomics (min key, fixed-point sum, max), so the results equal the CPU's bit for bit.
__global__ void checkKernel(StockView g, const CheckShape* shapes, const ToolShape* tools,
                            const CutPrimitive* prims, double mlo0, double mlo1, double mlo2,
                            double mhi0, double mhi1, double mhi2, double mr, double horizon,
                            double tolV, CheckResult* out) {
  const int p = blockIdx.x;
  const CutPrimitive c = prims[p];
  const CheckShape& s = shapes[c.tool];
  if (s.n == 0 && !s.cutter) return;
  const double mlo[3] = {mlo0, mlo1, mlo2}, mhi[3] = {mhi0, mhi1, mhi2};
  for (int u = 0; u < checkUnits(s); ++u) {
    const BrickRange r = checkBricks(g, unitBox(s, u), c, mlo, mhi, mr, horizon);
    if (r.empty()) continue;
    const long long ni = r.i1 - r.i0 + 1, nj = r.j1 - r.j0 + 1, nk = r.k1 - r.k0 + 1;
    const long long total = ni * nj * nk * kBV;
    const double v = g.voxel;
    for (long long q = (long long)blockIdx.y * blockDim.x + threadIdx.x; q < total;
         q += (long long)gridDim.y * blockDim.x) {
      const int l = int(q % kBV);
      const long long bq = q / kBV;
      const int bi = r.i0 + int(bq % ni), bj = r.j0 + int((bq / ni) % nj),
                bk = r.k0 + int(bq / (ni * nj));
      const int b = bi + g.bx * (bj + g.by * bk);
      const uint32_t t = g.table[b];
      if (t == kTagOutside) continue;
      const int li = l % kB, lj = (l / kB) % kB, lk = l / (kB * kB);
      const int i = bi * kB + li, j = bj * kB + lj, k = bk * kB + lk;
      if (i >= g.nx || j >= g.ny || k >= g.nz) continue;
      const uint8_t byte = t >= 2 ? g.pool[size_t(t - 2) * kBV + l] : uint8_t(255);
      if (byte == 0) continue;
      unsigned long long key[kNumCls], vol[kNumCls];
      unsigned int need;
      checkVoxel(s, tools[c.tool], c, g.ox + v * i, g.oy + v * j, g.oz + v * k,
                 decodeTarget(byte, g.w), horizon, v, tolV,
                 uint32_t(b) * uint32_t(kBV) + uint32_t(l), u, key, vol, &need);
      for (int cl = 0; cl < kNumCls; ++cl) {
        if (key[cl] != kNoGap) atomicMin(&out[p].minKey[cl], key[cl]);
        if (vol[cl]) atomicAdd(&out[p].volume[cl], vol[cl]);
      }
      if (need) atomicMax(&out[p].needKey, need);
    }
  }
}

// Sync (v1): one warp per brick classifies it as Stock::compact does (voxels past the grid's
// edge are padding; all 0 -> outside, all 255 and never cut -> inside, else keep) and lists the
// kept slots the host lacks: written by the cut (dirty) or allocated here (>= hostSlots).
__global__ void compactKernel(StockView g, const uint8_t* dirty, uint32_t hostSlots, int nb,
                              uint8_t* verdict, uint32_t* fetch, unsigned int* fetchCount) {
  const int lane = int(threadIdx.x) & 31;
  const int warps = int(blockDim.x) >> 5;
  for (int b = int(blockIdx.x) * warps + (int(threadIdx.x) >> 5); b < nb;
       b += int(gridDim.x) * warps) {
    const uint32_t t = g.table[b];  // warp-uniform
    if (t < 2) {
      if (lane == 0) verdict[b] = kVerdictKeep;
      continue;
    }
    const uint32_t slot = t - 2;
    const int bi = b % g.bx, bj = (b / g.bx) % g.by, bk = b / (g.bx * g.by);
    bool all0 = true, all255 = true, cut = false;
    const size_t base = size_t(slot) * kBV;
    for (int e = 0; e < kBV / 32; ++e) {
      const int idx = lane * (kBV / 32) + e;
      const int li = idx % kB, lj = (idx / kB) % kB, lk = idx / (kB * kB);
      if (bi * kB + li >= g.nx || bj * kB + lj >= g.ny || bk * kB + lk >= g.nz) continue;
      const uint8_t v = g.pool[base + idx];
      all0 = all0 && v == 0;
      all255 = all255 && v == 255;
      cut = cut || g.moves[base + idx] != kNoMove;
    }
    all0 = __all_sync(0xffffffffu, all0);
    all255 = __all_sync(0xffffffffu, all255);
    cut = __any_sync(0xffffffffu, cut);
    if (lane == 0) {
      const uint8_t vd = all0 ? kVerdictOutside : (all255 && !cut) ? kVerdictInside : kVerdictKeep;
      verdict[b] = vd;
      if (vd == kVerdictKeep && (slot >= hostSlots || dirty[slot]))
        fetch[atomicAdd(fetchCount, 1u)] = slot;
    }
  }
}

// Sync (v1): packs n listed slots (attribution, then bytes) for one copy to the host; a block of
// 128 threads per slot, 16-byte words.
__global__ void gatherKernel(const uint8_t* pool, const uint32_t* moves, const uint32_t* slots,
                             int n, uint32_t* outMoves, uint8_t* outBytes) {
  const int i = blockIdx.x;
  if (i >= n) return;
  const size_t slot = slots[i];
  const uint4* m = reinterpret_cast<const uint4*>(moves + slot * kBV);
  uint4* om = reinterpret_cast<uint4*>(outMoves + size_t(i) * kBV);
  for (int q = threadIdx.x; q < kBV * 4 / 16; q += blockDim.x) om[q] = m[q];
  const uint4* p = reinterpret_cast<const uint4*>(pool + slot * kBV);
  uint4* ob = reinterpret_cast<uint4*>(outBytes + size_t(i) * kBV);
  for (int q = threadIdx.x; q < kBV / 16; q += blockDim.x) ob[q] = p[q];
}

}  // namespace

struct CudaRemovalCore::State {
  State(const StockView& geom, const uint32_t* table, size_t tableCount, const uint8_t* pool,
        const uint32_t* moves, size_t slots, const ToolShape* tools, size_t toolCount,
        const double* mlo, const double* mhi, double mr, const uint8_t* movesSet)
      : geom_(geom), tools_(tools, tools + toolCount), tableCount_(tableCount),
        hostSlots_(slots) {
    for (int a = 0; a < 3; ++a) {
      mlo_[a] = mlo[a];
      mhi_[a] = mhi[a];
    }
    mr_ = mr;
    v0_ = std::getenv("VOXCAM_SIM_CUDA_V0") != nullptr;
    prof_.on = std::getenv("VOXCAM_SIM_CUDA_PROFILE") != nullptr;
    check(cudaStreamCreate(&stream_), "stream");
    check(cudaMallocHost(&h_ctl_, sizeof(Ctl)), "pinned counters");
    if (prof_.on)
      for (cudaEvent_t& e : ev_) check(cudaEventCreate(&e), "event");
    // K3 is persistent: as many blocks as fit on the device at once.
    int dev = 0, sms = 0, perSm = 0;
    check(cudaGetDevice(&dev), "device");
    check(cudaDeviceGetAttribute(&sms, cudaDevAttrMultiProcessorCount, dev), "SM count");
    check(cudaOccupancyMaxActiveBlocksPerMultiprocessor(&perSm, cutKernelFast, kCutThreads, 0),
          "cut kernel occupancy");
    if (perSm < 1)
      throw std::runtime_error("CUDA cut kernel: no block of " + std::to_string(kCutThreads) +
                               " threads fits on this device (registers)");
    cutBlocks_ = sms * perSm;
    if (prof_.on) {
      cudaFuncAttributes fa{};
      check(cudaFuncGetAttributes(&fa, cutKernelFast), "cut kernel attributes");
      std::fprintf(stderr,
                   "[sim cuda] %s pipeline; cut kernel: %d registers, %zu B local, %d blocks "
                   "of %d per SM x %d SMs\n",
                   v0_ ? "v0" : "v1", fa.numRegs, size_t(fa.localSizeBytes), perSm, kCutThreads,
                   sms);
    }
    const auto tUp = std::chrono::steady_clock::now();
    upload(table, pool, moves, slots, movesSet);
    if (prof_.on) {
      size_t withMoves = slots;
      if (movesSet) withMoves = size_t(std::count(movesSet, movesSet + slots, uint8_t(1)));
      std::fprintf(stderr, "[sim cuda] upload: %zu slots (%zu with attribution), %.1f ms\n",
                   slots, withMoves,
                   1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - tUp)
                             .count());
    }
    d_tools_ = deviceAlloc<ToolShape>(tools_.size(), "tool shapes");
    check(cudaMemcpy(d_tools_, tools_.data(), tools_.size() * sizeof(ToolShape),
                     cudaMemcpyHostToDevice),
          "upload tools");
  }

  ~State() {
    cudaFree(d_.table);
    cudaFree(d_.pool);
    cudaFree(d_.moves);
    cudaFree(d_.dirty);
    cudaFree(d_epoch_);
    cudaFree(d_ctl_);  // d_.next and d_.overflow point into it
    cudaFree(d_keys2_);
    cudaFree(d_temp_);
    cudaFreeHost(h_prims_);
    cudaFreeHost(h_res_);
    cudaFreeHost(h_ctl_);
    if (stream_) cudaStreamDestroy(stream_);
    for (cudaEvent_t e : ev_)
      if (e) cudaEventDestroy(e);
    if (prof_.on) prof_.print();
    cudaFree(d_tools_);
    cudaFree(d_prims_);
    cudaFree(d_res_);
    cudaFree(d_keys_);
    cudaFree(d_count_);
    cudaFree(d_flags_);
    cudaFree(d_pos_);
    cudaFree(d_starts_);
    cudaFree(d_cprims_);
    cudaFree(d_cres_);
    cudaFree(d_cshapes_);
  }

  void apply(const CutPrimitive* prims, size_t n, PrimResult* results) {
    const auto t0 = std::chrono::steady_clock::now();
    if (prof_.on && prof_.batches > 0)
      prof_.hostBetween += std::chrono::duration<double>(t0 - prof_.lastEnd).count();
    if (v0_)
      applyV0(prims, n, results);
    else
      applyFast(prims, n, results);
    prof_.lastEnd = std::chrono::steady_clock::now();
    if (prof_.on) {
      ++prof_.batches;
      prof_.prims += n;
      prof_.applyWall += std::chrono::duration<double>(prof_.lastEnd - t0).count();
    }
  }

  // v1 (see the top of the file). Two host synchronisations: the counters after K1, and the
  // results at the end.
  void applyFast(const CutPrimitive* prims, size_t n, PrimResult* results) {
    for (size_t i = 0; i < n; ++i) results[i] = PrimResult{0, {0, 0, 0}};
    if (n == 0) return;
    const double v = geom_.voxel, w = geom_.w;
    const double hd = 0.5 * std::sqrt(3.0) * (kB - 1) * v;
    const double hd4 = 0.5 * std::sqrt(3.0) * (kS - 1) * v;
    const double tolB = brickTolerance(v), tolV = voxelTolerance(v);
    const double lo = -(hd + w), hi = hd + w + tolB;
    const double lo4 = -(hd4 + w), hi4 = hd4 + w + tolB;
    if (n > 0x7fffffffu) throw std::runtime_error("CUDA removal: batch too large");
    if (n > pinnedCap_) {
      cudaFreeHost(h_prims_);
      cudaFreeHost(h_res_);
      h_prims_ = nullptr;
      h_res_ = nullptr;
      pinnedCap_ = std::max(n, 2 * pinnedCap_);
      check(cudaMallocHost(&h_prims_, pinnedCap_ * sizeof(CutPrimitive)), "pinned primitives");
      check(cudaMallocHost(&h_res_, pinnedCap_ * sizeof(PrimResult)), "pinned results");
    }
    ensure(d_prims_, primCap_, n, "primitives");
    ensure(d_res_, resCap_, n, "results");
    // Start with room for 64 pairs per primitive (the 0.1 mm finishing bench has ~56); K1 is
    // re-run with a bigger buffer when it finds more.
    if (keyCap_ < 64 * n) growKeys(64 * n);
    std::memcpy(h_prims_, prims, n * sizeof(CutPrimitive));
    rec(0);
    check(cudaMemcpyAsync(d_prims_, h_prims_, n * sizeof(CutPrimitive), cudaMemcpyHostToDevice,
                          stream_),
          "upload primitives");
    check(cudaMemsetAsync(d_res_, 0, n * sizeof(PrimResult), stream_), "clear results");
    const StockView g = view();
    uint32_t np = 0;
    ++epoch_;
    check(cudaMemsetAsync(&d_ctl_->fresh, 0, sizeof(uint32_t), stream_), "clear fresh count");
    for (int attempt = 0;; ++attempt) {
      check(cudaMemsetAsync(&d_ctl_->count, 0, sizeof(uint32_t), stream_), "clear count");
      rec(1);
      pairsKernel<<<unsigned(n), 128, 0, stream_>>>(g, d_tools_, d_prims_, int(n), mlo_[0],
                                                    mlo_[1], mlo_[2], mhi_[0], mhi_[1], mhi_[2],
                                                    mr_, lo, hi, tolB, d_keys_, &d_ctl_->count,
                                                    unsigned(keyCap_), d_epoch_, epoch_,
                                                    &d_ctl_->fresh);
      checkLaunch("pairs kernel");
      rec(2);
      check(cudaMemcpyAsync(h_ctl_, d_ctl_, sizeof(Ctl), cudaMemcpyDeviceToHost, stream_),
            "read counters");
      check(cudaStreamSynchronize(stream_), "pairs kernel");
      np = h_ctl_->count;
      if (np <= keyCap_) break;
      if (attempt > 0 || np > 0x7fffffffu)
        throw std::runtime_error("CUDA removal: too many brick pairs in a batch");
      growKeys(size_t(np) + np / 4);
    }
    if (prof_.on) prof_.pairs += np;
    if (np == 0) {
      if (prof_.on) prof_.addPhases(ev_, false);
      return;  // nothing flagged either
    }
    // Room for every uniform-inside brick of the batch to need a new slot, so K2 cannot
    // overflow.
    const uint32_t first = std::min(h_ctl_->next, d_.capacity);
    while (size_t(d_.capacity) - first < h_ctl_->fresh) grow(d_.capacity);
    // Sort (brick, primitive) keys: brick bits above bit 32.
    int endBit = 33;
    while (endBit < 64 && (uint64_t(1) << (endBit - 32)) < tableCount_) ++endBit;
    rec(3);
    cub::DoubleBuffer<unsigned long long> db(d_keys_, d_keys2_);
    size_t need = 0;
    check(cub::DeviceRadixSort::SortKeys(nullptr, need, db, int(np), 0, endBit, stream_),
          "sort size");
    if (need > tempCap_) {
      cudaFree(d_temp_);
      d_temp_ = nullptr;
      tempCap_ = std::max(need, 2 * tempCap_);
      d_temp_ = deviceAlloc<unsigned char>(tempCap_, "sort buffer");
    }
    check(cub::DeviceRadixSort::SortKeys(d_temp_, need, db, int(np), 0, endBit, stream_), "sort");
    checkLaunch("sort");
    const unsigned long long* keys = db.Current();
    rec(4);
    ensure(d_starts_, startCap_, size_t(np) + 1, "starts");
    check(cudaMemsetAsync(&d_ctl_->groups, 0, 2 * sizeof(uint32_t), stream_), "clear groups");
    allocGroupsKernel<<<(np + 255) / 256, 256, 0, stream_>>>(view(), d_tools_, d_prims_, keys,
                                                             int(np), d_ctl_, d_.capacity, lo,
                                                             hi, tolB, d_res_, d_starts_);
    checkLaunch("alloc kernel");
    rec(5);
    const unsigned blocks = unsigned(std::min<size_t>(np, size_t(cutBlocks_)));
    cutKernelFast<<<blocks, kCutThreads, 0, stream_>>>(view(), d_tools_, d_prims_, keys, int(np),
                                                       d_starts_, d_ctl_, first, lo, lo4, hi4,
                                                       tolB, tolV, d_res_, d_.dirty);
    checkLaunch("cut kernel");
    rec(6);
    check(cudaMemcpyAsync(h_res_, d_res_, n * sizeof(PrimResult), cudaMemcpyDeviceToHost,
                          stream_),
          "download results");
    check(cudaMemcpyAsync(h_ctl_, d_ctl_, sizeof(Ctl), cudaMemcpyDeviceToHost, stream_),
          "read counters");
    rec(7);
    check(cudaStreamSynchronize(stream_), "cut kernel");
    if (h_ctl_->overflow) throw std::runtime_error("CUDA removal: brick pool overflow");
    std::memcpy(results, h_res_, n * sizeof(PrimResult));
    if (prof_.on) {
      prof_.groups += h_ctl_->groups;
      prof_.addPhases(ev_, true);
    }
  }

  void checkCollisions(const CutPrimitive* prims, size_t n, const CheckShape* shapes,
                       size_t nShapes, double horizon, CheckResult* out) {
    for (size_t i = 0; i < n; ++i) {
      for (int k = 0; k < kNumCls; ++k) {
        out[i].minKey[k] = kNoGap;
        out[i].volume[k] = 0;
      }
      out[i].needKey = 0;
      out[i].pad = 0;
    }
    if (n == 0) return;
    ensure(d_cprims_, cprimCap_, n, "check primitives");
    ensure(d_cres_, cresCap_, n, "check results");
    ensure(d_cshapes_, cshapeCap_, nShapes, "check shapes");
    check(cudaMemcpyAsync(d_cprims_, prims, n * sizeof(CutPrimitive), cudaMemcpyHostToDevice,
                          stream_),
          "upload check primitives");
    check(cudaMemcpyAsync(d_cshapes_, shapes, nShapes * sizeof(CheckShape), cudaMemcpyHostToDevice,
                          stream_),
          "upload check shapes");
    check(cudaMemcpyAsync(d_cres_, out, n * sizeof(CheckResult), cudaMemcpyHostToDevice, stream_),
          "clear check results");
    if (n > 0x7fffffffu) throw std::runtime_error("CUDA collision check: batch too large");
    const dim3 grid(unsigned(n), 64);
    checkKernel<<<grid, 256, 0, stream_>>>(view(), d_cshapes_, d_tools_, d_cprims_, mlo_[0],
                                           mlo_[1], mlo_[2], mhi_[0], mhi_[1], mhi_[2], mr_,
                                           horizon, voxelTolerance(geom_.voxel), d_cres_);
    checkLaunch("collision check kernel");
    check(cudaMemcpyAsync(out, d_cres_, n * sizeof(CheckResult), cudaMemcpyDeviceToHost, stream_),
          "download check results");
    check(cudaStreamSynchronize(stream_), "collision check kernel");
  }

  // Session 2's pipeline (VOXCAM_SIM_CUDA_V0=1), kept for back-to-back timing.
  void applyV0(const CutPrimitive* prims, size_t n, PrimResult* results) {
    for (size_t i = 0; i < n; ++i) results[i] = PrimResult{0, {0, 0, 0}};
    if (n == 0) return;
    const double v = geom_.voxel, w = geom_.w;
    const double hd = 0.5 * std::sqrt(3.0) * (kB - 1) * v;
    const double tolB = brickTolerance(v), tolV = voxelTolerance(v);
    const double lo = -(hd + w), hi = hd + w + tolB;
    const StockView g = view();
    // Upper bound of the pairs from the ranges alone (host, cheap).
    size_t bound = 0;
    for (size_t p = 0; p < n; ++p) {
      const BrickRange r = primBricks(g, tools_[prims[p].tool], prims[p], mlo_, mhi_, mr_);
      if (!r.empty())
        bound += size_t(r.i1 - r.i0 + 1) * size_t(r.j1 - r.j0 + 1) * size_t(r.k1 - r.k0 + 1);
    }
    ensure(d_prims_, primCap_, n, "primitives");
    ensure(d_res_, resCap_, n, "results");
    check(cudaMemcpy(d_prims_, prims, n * sizeof(CutPrimitive), cudaMemcpyHostToDevice),
          "upload primitives");
    check(cudaMemset(d_res_, 0, n * sizeof(PrimResult)), "clear results");
    if (bound == 0) return;
    if (bound > 0x7fffffffu) throw std::runtime_error("CUDA removal: batch too large");
    ensure(d_keys_, keyCap_, bound, "pair keys");
    if (!d_count_) d_count_ = deviceAlloc<unsigned int>(1, "counter");
    check(cudaMemset(d_count_, 0, sizeof(unsigned int)), "clear counter");
    pairsKernel<<<unsigned(n), 128>>>(g, d_tools_, d_prims_, int(n), mlo_[0], mlo_[1], mlo_[2],
                                      mhi_[0], mhi_[1], mhi_[2], mr_, lo, hi, tolB, d_keys_,
                                      d_count_, unsigned(bound), nullptr, 0u, nullptr);
    check(cudaGetLastError(), "pairs kernel");
    unsigned int np = 0;
    check(cudaMemcpy(&np, d_count_, sizeof np, cudaMemcpyDeviceToHost), "pair count");
    if (np > 0) {
      thrust::sort(thrust::device, thrust::device_pointer_cast(d_keys_),
                   thrust::device_pointer_cast(d_keys_ + np));
      // K2: allocation, growing the pool and re-running while it overflows.
      uint32_t first = 0;
      check(cudaMemcpy(&first, d_.next, sizeof first, cudaMemcpyDeviceToHost), "next");
      for (;;) {
        check(cudaMemset(d_.overflow, 0, sizeof(uint32_t)), "clear overflow");
        allocKernel<<<(np + 255) / 256, 256>>>(view(), d_tools_, d_prims_, d_keys_, int(np),
                                               d_.next, d_.overflow, d_.capacity, lo, hi, tolB,
                                               d_res_);
        check(cudaGetLastError(), "alloc kernel");
        uint32_t over = 0;
        check(cudaMemcpy(&over, d_.overflow, sizeof over, cudaMemcpyDeviceToHost), "overflow");
        if (!over) break;
        grow(d_.capacity);
        const uint32_t cap = d_.capacity_prev;
        check(cudaMemcpy(d_.next, &cap, sizeof cap, cudaMemcpyHostToDevice), "reset next");
      }
      uint32_t last = 0;
      check(cudaMemcpy(&last, d_.next, sizeof last, cudaMemcpyDeviceToHost), "next");
      last = std::min(last, d_.capacity);
      if (last > first) {
        const size_t count = size_t(last - first) * kBV;
        fillKernel<<<unsigned((count + 255) / 256), 256>>>(d_.pool, d_.moves,
                                                           size_t(first) * kBV, count);
        check(cudaGetLastError(), "fill kernel");
      }
      // Group starts.
      ensure(d_flags_, flagCap_, np, "flags");
      ensure(d_pos_, posCap_, np, "positions");
      ensure(d_starts_, startCap_, size_t(np) + 1, "starts");
      startFlagsKernel<<<(np + 255) / 256, 256>>>(d_keys_, int(np), d_flags_);
      thrust::exclusive_scan(thrust::device, thrust::device_pointer_cast(d_flags_),
                             thrust::device_pointer_cast(d_flags_ + np),
                             thrust::device_pointer_cast(d_pos_));
      startScatterKernel<<<(np + 255) / 256, 256>>>(d_flags_, d_pos_, int(np), d_starts_);
      int lastPos = 0, lastFlag = 0;
      check(cudaMemcpy(&lastPos, d_pos_ + np - 1, sizeof lastPos, cudaMemcpyDeviceToHost), "pos");
      check(cudaMemcpy(&lastFlag, d_flags_ + np - 1, sizeof lastFlag, cudaMemcpyDeviceToHost),
            "flag");
      const int groups = lastPos + lastFlag;
      cutKernel<<<unsigned(groups), kBV>>>(view(), d_tools_, d_prims_, d_keys_, d_starts_, tolV,
                                           d_res_);
      check(cudaGetLastError(), "cut kernel");
    }
    check(cudaMemcpy(results, d_res_, n * sizeof(PrimResult), cudaMemcpyDeviceToHost),
          "download results");
  }

  size_t usedSlots() const {
    uint32_t used = 0;
    check(cudaMemcpy(&used, d_.next, sizeof used, cudaMemcpyDeviceToHost), "next");
    return std::min(used, d_.capacity);
  }

  void download(uint32_t* table, uint8_t* pool, uint32_t* moves, size_t slots) const {
    check(cudaMemcpy(table, d_.table, tableCount_ * sizeof(uint32_t), cudaMemcpyDeviceToHost),
          "download table");
    check(cudaMemcpy(pool, d_.pool, slots * kBV, cudaMemcpyDeviceToHost), "download pool");
    check(cudaMemcpy(moves, d_.moves, slots * kBV * sizeof(uint32_t), cudaMemcpyDeviceToHost),
          "download attribution");
  }

  // See CudaRemovalCore::downloadForCompact. The listed slots go through two device staging
  // chunks and two pinned chunks: while the host scatters chunk c - 1 (the sink), the device
  // packs and copies chunk c.
  bool downloadForCompact(uint32_t* table, uint8_t* verdict, const std::function<void()>& placed,
                          const CudaRemovalCore::SlotSink& sink) const {
    if (v0_) return false;
    const auto t0 = std::chrono::steady_clock::now();
    const size_t used = usedSlots();
    constexpr int kChunk = 2048;  // slots per chunk: 5 MiB
    uint8_t* d_verdict = nullptr;
    uint32_t* d_fetch = nullptr;
    uint32_t* d_stage[2] = {nullptr, nullptr};  // attribution of a chunk
    uint8_t* d_stageB[2] = {nullptr, nullptr};  // bytes of a chunk
    unsigned char* h_stage[2] = {nullptr, nullptr};
    cudaEvent_t done[2] = {nullptr, nullptr};
    const auto release = [&] {
      cudaFree(d_verdict);
      cudaFree(d_fetch);
      for (int i = 0; i < 2; ++i) {
        cudaFree(d_stage[i]);
        cudaFree(d_stageB[i]);
        cudaFreeHost(h_stage[i]);
        if (done[i]) cudaEventDestroy(done[i]);
      }
    };
    try {
      d_verdict = deviceAlloc<uint8_t>(tableCount_, "verdicts");
      d_fetch = deviceAlloc<uint32_t>(std::max<size_t>(used, 1), "slots to download");
      const size_t chunkBytes = size_t(kChunk) * kBV * (sizeof(uint32_t) + 1);
      for (int i = 0; i < 2; ++i) {
        d_stage[i] = deviceAlloc<uint32_t>(size_t(kChunk) * kBV, "staging");
        d_stageB[i] = deviceAlloc<uint8_t>(size_t(kChunk) * kBV, "staging");
        check(cudaMallocHost(&h_stage[i], chunkBytes), "pinned staging");
        check(cudaEventCreateWithFlags(&done[i], cudaEventDisableTiming), "event");
      }
      check(cudaMemsetAsync(&d_ctl_->count, 0, sizeof(uint32_t), stream_), "clear count");
      const int nb = int(tableCount_);
      compactKernel<<<unsigned(std::min<size_t>((tableCount_ + 7) / 8, 65536)), 256, 0,
                      stream_>>>(view(), d_.dirty, uint32_t(hostSlots_), nb, d_verdict, d_fetch,
                                 &d_ctl_->count);
      checkLaunch("compact kernel");
      check(cudaMemcpyAsync(h_ctl_, d_ctl_, sizeof(Ctl), cudaMemcpyDeviceToHost, stream_),
            "read counters");
      check(cudaStreamSynchronize(stream_), "compact kernel");
      const size_t nf = h_ctl_->count;
      check(cudaMemcpy(table, d_.table, tableCount_ * sizeof(uint32_t), cudaMemcpyDeviceToHost),
            "download table");
      check(cudaMemcpy(verdict, d_verdict, tableCount_, cudaMemcpyDeviceToHost),
            "download verdicts");
      std::vector<uint32_t> fetch(nf);
      check(cudaMemcpy(fetch.data(), d_fetch, nf * sizeof(uint32_t), cudaMemcpyDeviceToHost),
            "download slot list");
      placed();
      const size_t chunks = (nf + kChunk - 1) / kChunk;
      const auto consume = [&](size_t c) {
        const int bufIdx = int(c & 1);
        check(cudaEventSynchronize(done[bufIdx]), "download chunk");
        const size_t n = std::min<size_t>(kChunk, nf - c * kChunk);
        const uint32_t* hm = reinterpret_cast<const uint32_t*>(h_stage[bufIdx]);
        const uint8_t* hb = h_stage[bufIdx] + size_t(kChunk) * kBV * sizeof(uint32_t);
        sink(fetch.data() + c * kChunk, n, hb, hm);
      };
      for (size_t c = 0; c < chunks; ++c) {
        const int bufIdx = int(c & 1);
        const size_t n = std::min<size_t>(kChunk, nf - c * kChunk);
        gatherKernel<<<unsigned(n), 128, 0, stream_>>>(d_.pool, d_.moves, d_fetch + c * kChunk,
                                                       int(n), d_stage[bufIdx],
                                                       d_stageB[bufIdx]);
        checkLaunch("gather kernel");
        check(cudaMemcpyAsync(h_stage[bufIdx], d_stage[bufIdx], n * kBV * sizeof(uint32_t),
                              cudaMemcpyDeviceToHost, stream_),
              "download chunk");
        check(cudaMemcpyAsync(h_stage[bufIdx] + size_t(kChunk) * kBV * sizeof(uint32_t),
                              d_stageB[bufIdx], n * kBV, cudaMemcpyDeviceToHost, stream_),
              "download chunk");
        check(cudaEventRecord(done[bufIdx], stream_), "event");
        if (c > 0) consume(c - 1);  // overlaps the copy of chunk c
      }
      if (chunks > 0) consume(chunks - 1);
      if (prof_.on)
        std::fprintf(stderr,
                     "[sim cuda] sync: %zu of %zu used slots downloaded (%zu uploaded), %.1f ms\n",
                     nf, used, hostSlots_,
                     1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
                               .count());
    } catch (...) {
      release();
      throw;
    }
    release();
    return true;
  }

  // Attribution upload: slots whose attribution is all kNoMove (movesSet) come from a memset;
  // runs of the others are copied (all of them at once when there are many runs).
  void uploadMoves(const uint32_t* moves, size_t slots, const uint8_t* movesSet) {
    const size_t bytesPerSlot = kBV * sizeof(uint32_t);
    std::vector<std::pair<size_t, size_t>> runs;  // [first, end) slots to copy
    if (movesSet) {
      for (size_t s = 0; s < slots;) {
        if (!movesSet[s]) {
          ++s;
          continue;
        }
        size_t e = s;
        while (e < slots && movesSet[e]) ++e;
        runs.push_back({s, e});
        s = e;
      }
    }
    if (!movesSet || runs.size() > 256) {
      check(cudaMemcpy(d_.moves, moves, slots * bytesPerSlot, cudaMemcpyHostToDevice),
            "upload attribution");
      return;
    }
    check(cudaMemset(d_.moves, 0xff, slots * bytesPerSlot), "clear attribution");  // kNoMove
    for (const auto& [a, e] : runs)
      check(cudaMemcpy(d_.moves + a * kBV, moves + a * kBV, (e - a) * bytesPerSlot,
                       cudaMemcpyHostToDevice),
            "upload attribution");
  }

 private:
  struct Device : DeviceState {
    uint32_t capacity_prev = 0;
  };

  template <typename T>
  static void ensure(T*& ptr, size_t& cap, size_t n, const char* what) {
    if (n <= cap) return;
    cudaFree(ptr);
    cap = std::max(n, cap * 2);
    ptr = deviceAlloc<T>(cap, what);
  }

  StockView view() const {
    StockView g = geom_;
    g.table = d_.table;
    g.pool = d_.pool;
    g.moves = d_.moves;
    return g;
  }

  void upload(const uint32_t* table, const uint8_t* pool, const uint32_t* moves, size_t slots,
              const uint8_t* movesSet) {
    // Headroom for the surface the cut adds: as many again, at least 64k bricks (160 MiB).
    size_t cap = std::max<size_t>(2 * slots, slots + 65536);
    size_t freeB = 0, totalB = 0;
    check(cudaMemGetInfo(&freeB, &totalB), "memory info");
    const size_t perBrick = kBV * (1 + sizeof(uint32_t));
    cap = std::min(cap, std::max(slots + 1024, size_t(0.8 * double(freeB)) / perBrick));
    if (size_t(0.9 * double(freeB)) / perBrick < slots)
      throw std::runtime_error("the stock does not fit in GPU memory");
    d_.table = deviceAlloc<uint32_t>(tableCount_, "brick table");
    d_.pool = deviceAlloc<uint8_t>(cap * kBV, "byte pool");
    d_.moves = deviceAlloc<uint32_t>(cap * kBV, "attribution pool");
    d_.dirty = deviceAlloc<uint8_t>(cap, "written slots");
    check(cudaMemset(d_.dirty, 0, cap), "clear written slots");
    d_epoch_ = deviceAlloc<uint32_t>(tableCount_, "brick epochs");
    check(cudaMemset(d_epoch_, 0, tableCount_ * sizeof(uint32_t)), "clear brick epochs");
    d_ctl_ = deviceAlloc<Ctl>(1, "counters");
    check(cudaMemset(d_ctl_, 0, sizeof(Ctl)), "clear counters");
    d_.next = &d_ctl_->next;
    d_.overflow = &d_ctl_->overflow;
    d_.capacity = uint32_t(cap);
    check(cudaMemcpy(d_.table, table, tableCount_ * sizeof(uint32_t), cudaMemcpyHostToDevice),
          "upload table");
    check(cudaMemcpy(d_.pool, pool, slots * kBV, cudaMemcpyHostToDevice), "upload pool");
    uploadMoves(moves, slots, movesSet);
    const uint32_t next = uint32_t(slots);
    check(cudaMemcpy(d_.next, &next, sizeof next, cudaMemcpyHostToDevice), "next");
  }

  void grow(uint32_t oldCap) {
    const size_t cap = size_t(oldCap) * 2;
    uint8_t* pool = deviceAlloc<uint8_t>(cap * kBV, "byte pool (grow)");
    uint32_t* moves = deviceAlloc<uint32_t>(cap * kBV, "attribution pool (grow)");
    check(cudaMemcpy(pool, d_.pool, size_t(oldCap) * kBV, cudaMemcpyDeviceToDevice), "grow");
    check(cudaMemcpy(moves, d_.moves, size_t(oldCap) * kBV * sizeof(uint32_t),
                     cudaMemcpyDeviceToDevice),
          "grow");
    uint8_t* dirty = deviceAlloc<uint8_t>(cap, "written slots (grow)");
    check(cudaMemcpy(dirty, d_.dirty, oldCap, cudaMemcpyDeviceToDevice), "grow");
    check(cudaMemset(dirty + oldCap, 0, cap - oldCap), "grow");
    cudaFree(d_.pool);
    cudaFree(d_.moves);
    cudaFree(d_.dirty);
    d_.pool = pool;
    d_.moves = moves;
    d_.dirty = dirty;
    d_.capacity_prev = oldCap;
    d_.capacity = uint32_t(cap);
  }

  // Per-phase device time (VOXCAM_SIM_CUDA_PROFILE=1), printed to stderr when the backend goes.
  struct Profile {
    bool on = false;
    size_t batches = 0, prims = 0, pairs = 0, groups = 0;
    double applyWall = 0, hostBetween = 0;  // s: inside apply(), and between apply() calls
    double ms[7] = {0, 0, 0, 0, 0, 0, 0};
    std::chrono::steady_clock::time_point lastEnd{};
    void addPhases(cudaEvent_t* ev, bool all) {
      const int last = all ? 7 : 2;
      for (int i = 0; i < last; ++i) {
        float t = 0;
        if (cudaEventElapsedTime(&t, ev[i], ev[i + 1]) == cudaSuccess) ms[i] += t;
      }
    }
    void print() const {
      static const char* names[7] = {"upload prims", "pairs K1",   "K1 read-back (host)",
                                     "sort",         "alloc K2",   "cut K3",
                                     "download results"};
      std::fprintf(stderr,
                   "[sim cuda] %zu batches, %zu primitives, %zu pairs, %zu brick groups; "
                   "apply() %.1f ms wall, host between batches %.1f ms\n",
                   batches, prims, pairs, groups, 1e3 * applyWall, 1e3 * hostBetween);
      for (int i = 0; i < 7; ++i) std::fprintf(stderr, "[sim cuda]   %-20s %8.2f ms\n", names[i], ms[i]);
    }
  };

  void rec(int i) {
    if (prof_.on) check(cudaEventRecord(ev_[i], stream_), "event");
  }

  void growKeys(size_t cap) {
    cudaFree(d_keys_);
    cudaFree(d_keys2_);
    d_keys_ = d_keys2_ = nullptr;
    keyCap_ = cap;
    d_keys_ = deviceAlloc<unsigned long long>(cap, "pair keys");
    d_keys2_ = deviceAlloc<unsigned long long>(cap, "pair keys (sort)");
  }

  bool v0_ = false;
  Profile prof_;
  cudaEvent_t ev_[8] = {};
  cudaStream_t stream_ = nullptr;
  Ctl* d_ctl_ = nullptr;
  Ctl* h_ctl_ = nullptr;
  CutPrimitive* h_prims_ = nullptr;
  PrimResult* h_res_ = nullptr;
  size_t pinnedCap_ = 0;
  unsigned long long* d_keys2_ = nullptr;
  unsigned char* d_temp_ = nullptr;
  size_t tempCap_ = 0;
  int cutBlocks_ = 1;
  StockView geom_;
  std::vector<ToolShape> tools_;
  size_t tableCount_;
  size_t hostSlots_;  // pool slots the host stock had at upload (it keeps their bytes)
  uint32_t* d_epoch_ = nullptr;  // per brick: the last batch whose K1 counted it (fresh)
  uint32_t epoch_ = 0;           // batches so far (v1)
  double mlo_[3], mhi_[3], mr_;
  mutable Device d_{};
  ToolShape* d_tools_ = nullptr;
  CutPrimitive* d_prims_ = nullptr;
  size_t primCap_ = 0;
  PrimResult* d_res_ = nullptr;
  size_t resCap_ = 0;
  unsigned long long* d_keys_ = nullptr;
  size_t keyCap_ = 0;
  unsigned int* d_count_ = nullptr;
  int* d_flags_ = nullptr;
  size_t flagCap_ = 0;
  int* d_pos_ = nullptr;
  size_t posCap_ = 0;
  int* d_starts_ = nullptr;
  size_t startCap_ = 0;
  CutPrimitive* d_cprims_ = nullptr;
  CheckResult* d_cres_ = nullptr;
  CheckShape* d_cshapes_ = nullptr;
  size_t cprimCap_ = 0, cresCap_ = 0, cshapeCap_ = 0;
};

CudaRemovalCore::CudaRemovalCore(const StockView& geom, const uint32_t* table, size_t tableCount,
                                 const uint8_t* pool, const uint32_t* moves, size_t slots,
                                 const ToolShape* tools, size_t toolCount, const double* mlo,
                                 const double* mhi, double mr, const uint8_t* movesSet)
    : st_(new State(geom, table, tableCount, pool, moves, slots, tools, toolCount, mlo, mhi, mr,
                    movesSet)) {}

CudaRemovalCore::~CudaRemovalCore() { delete st_; }

void CudaRemovalCore::apply(const CutPrimitive* prims, size_t n, PrimResult* results) {
  st_->apply(prims, n, results);
}

size_t CudaRemovalCore::usedSlots() const { return st_->usedSlots(); }

void CudaRemovalCore::download(uint32_t* table, uint8_t* pool, uint32_t* moves,
                               size_t slots) const {
  st_->download(table, pool, moves, slots);
}

void CudaRemovalCore::checkCollisions(const CutPrimitive* prims, size_t n, const CheckShape* shapes,
                                      size_t nShapes, double horizon, CheckResult* out) {
  st_->checkCollisions(prims, n, shapes, nShapes, horizon, out);
}

bool CudaRemovalCore::downloadForCompact(uint32_t* table, uint8_t* verdict,
                                         const std::function<void()>& placed,
                                         const SlotSink& sink) const {
  return st_->downloadForCompact(table, verdict, placed, sink);
}

}  // namespace voxcam::simulator::detail
