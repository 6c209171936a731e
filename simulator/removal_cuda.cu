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
#include <cuda_runtime.h>
#include <thrust/device_ptr.h>
#include <thrust/execution_policy.h>
#include <thrust/scan.h>
#include <thrust/sort.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <stdexcept>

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

struct DeviceState {
  uint32_t* table;
  uint8_t* pool;
  uint32_t* moves;
  uint32_t* next;     // next free pool slot
  uint32_t* overflow; // set when an allocation did not fit
  uint32_t capacity;  // pool slots
};

__global__ void pairsKernel(StockView g, const ToolShape* tools, const CutPrimitive* prims, int n,
                            double mlo0, double mlo1, double mlo2, double mhi0, double mhi1,
                            double mhi2, double mr, double lo, double hi, double tolB,
                            unsigned long long* keys, unsigned int* count,
                            unsigned int capacity) {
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
    if (g.table[b] == kTagOutside) continue;
    const double x = g.ox + v * (bi * kB + 0.5 * (kB - 1));
    const double y = g.oy + v * (bj * kB + 0.5 * (kB - 1));
    const double z = g.oz + v * (bk * kB + 0.5 * (kB - 1));
    double dc, dsh;
    const double d = sweptDistance(s, c, c.ca, c.sa, x, y, z, lo, hi, tolB, &dc, &dsh);
    if (d >= hi) continue;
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

}  // namespace

struct CudaRemovalCore::State {
  State(const StockView& geom, const uint32_t* table, size_t tableCount, const uint8_t* pool,
        const uint32_t* moves, size_t slots, const ToolShape* tools, size_t toolCount,
        const double* mlo, const double* mhi, double mr)
      : geom_(geom), tools_(tools, tools + toolCount), tableCount_(tableCount) {
    for (int a = 0; a < 3; ++a) {
      mlo_[a] = mlo[a];
      mhi_[a] = mhi[a];
    }
    mr_ = mr;
    upload(table, pool, moves, slots);
    d_tools_ = deviceAlloc<ToolShape>(tools_.size(), "tool shapes");
    check(cudaMemcpy(d_tools_, tools_.data(), tools_.size() * sizeof(ToolShape),
                     cudaMemcpyHostToDevice),
          "upload tools");
  }

  ~State() {
    cudaFree(d_.table);
    cudaFree(d_.pool);
    cudaFree(d_.moves);
    cudaFree(d_.next);
    cudaFree(d_.overflow);
    cudaFree(d_tools_);
    cudaFree(d_prims_);
    cudaFree(d_res_);
    cudaFree(d_keys_);
    cudaFree(d_count_);
    cudaFree(d_flags_);
    cudaFree(d_pos_);
    cudaFree(d_starts_);
  }

  void apply(const CutPrimitive* prims, size_t n, PrimResult* results) {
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
                                      d_count_, unsigned(bound));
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

  void upload(const uint32_t* table, const uint8_t* pool, const uint32_t* moves, size_t slots) {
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
    d_.next = deviceAlloc<uint32_t>(1, "next");
    d_.overflow = deviceAlloc<uint32_t>(1, "overflow");
    d_.capacity = uint32_t(cap);
    check(cudaMemcpy(d_.table, table, tableCount_ * sizeof(uint32_t), cudaMemcpyHostToDevice),
          "upload table");
    check(cudaMemcpy(d_.pool, pool, slots * kBV, cudaMemcpyHostToDevice), "upload pool");
    check(cudaMemcpy(d_.moves, moves, slots * kBV * sizeof(uint32_t), cudaMemcpyHostToDevice),
          "upload attribution");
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
    cudaFree(d_.pool);
    cudaFree(d_.moves);
    d_.pool = pool;
    d_.moves = moves;
    d_.capacity_prev = oldCap;
    d_.capacity = uint32_t(cap);
  }

  StockView geom_;
  std::vector<ToolShape> tools_;
  size_t tableCount_;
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
};

CudaRemovalCore::CudaRemovalCore(const StockView& geom, const uint32_t* table, size_t tableCount,
                                 const uint8_t* pool, const uint32_t* moves, size_t slots,
                                 const ToolShape* tools, size_t toolCount, const double* mlo,
                                 const double* mhi, double mr)
    : st_(new State(geom, table, tableCount, pool, moves, slots, tools, toolCount, mlo, mhi, mr)) {}

CudaRemovalCore::~CudaRemovalCore() { delete st_; }

void CudaRemovalCore::apply(const CutPrimitive* prims, size_t n, PrimResult* results) {
  st_->apply(prims, n, results);
}

size_t CudaRemovalCore::usedSlots() const { return st_->usedSlots(); }

void CudaRemovalCore::download(uint32_t* table, uint8_t* pool, uint32_t* moves,
                               size_t slots) const {
  st_->download(table, pool, moves, slots);
}

}  // namespace voxcam::simulator::detail
