// CUDA backend of the measurement's per-sample evaluation: one thread per surface sample runs
// MeasureEval::alongNormal (measure_impl.h), the same function the CPU loop in measure.cpp runs,
// on a device copy of the regenerated primitives, their culling hierarchy, the stock's brick
// table, byte pool and attribution pool.
//
// Two tiers of list storage: (1) every sample with small lists in local memory (kTier1Moves moves,
// kTier1Prims kept primitives); the samples that overflow them are collected and (2) re-run in
// chunks with large lists in global memory (4-axis programs keep hundreds of fine rotary
// sub-steps); what still overflows is flagged for the host. The mesh-dependent corrections
// (gouge depth inside the part, residual within the Voronoi cell) run on the host afterwards.
#include <cuda_runtime.h>

#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <string>
#include <vector>

#include "simulator/measure_cuda.h"

namespace voxcam::simulator::detail {

namespace {

constexpr int kTier1Moves = 32, kTier1Prims = 32;
constexpr int kTier2Moves = 1024, kTier2Prims = 16384;
constexpr int kTier2Chunk = 4096;  // samples in flight in tier 2 (~1.6 GB of lists)

void check(cudaError_t e, const char* what) {
  if (e != cudaSuccess)
    throw std::runtime_error(std::string("CUDA ") + what + ": " + cudaGetErrorString(e));
}

template <typename T>
T* upload(const T* host, size_t n, const char* what) {
  void* p = nullptr;
  check(cudaMalloc(&p, std::max<size_t>(n, 1) * sizeof(T)), what);
  if (n > 0 && host) check(cudaMemcpy(p, host, n * sizeof(T), cudaMemcpyHostToDevice), what);
  return static_cast<T*>(p);
}

__device__ void evalOne(const MeasureView& g, const BlankShape& blank, const double* pn, uint32_t s,
                        SpanScratch& sc, MeasureResult* out, uint32_t* overflowIdx,
                        unsigned int* overflowCount) {
  const V3 p{pn[6 * size_t(s)], pn[6 * size_t(s) + 1], pn[6 * size_t(s) + 2]};
  const V3 n{pn[6 * size_t(s) + 3], pn[6 * size_t(s) + 4], pn[6 * size_t(s) + 5]};
  const MeasureEval<BlankShape> e{g, blank};
  const MeasureResult r = e.alongNormal(p, n, sc);
  if (sc.overflow) {
    overflowIdx[atomicAdd(overflowCount, 1u)] = s;
    return;
  }
  out[s] = r;
}

__global__ void tier1Kernel(MeasureView g, BlankShape blank, const double* pn, uint32_t n,
                            MeasureResult* out, uint32_t* overflowIdx,
                            unsigned int* overflowCount) {
  const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= n) return;
  uint32_t mv[2 * kTier1Moves];
  double d[2 * kTier1Prims];
  uint32_t p[2 * kTier1Prims];
  SpanScratch sc;
  bindScratch(sc, mv, kTier1Moves, d, p, kTier1Prims);
  evalOne(g, blank, pn, i, sc, out, overflowIdx, overflowCount);
}

__global__ void tier2Kernel(MeasureView g, BlankShape blank, const double* pn, const uint32_t* idx,
                            uint32_t n, MeasureResult* out, uint32_t* mvBuf, double* dBuf,
                            uint32_t* pBuf, uint32_t* overflowIdx, unsigned int* overflowCount) {
  const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= n) return;
  SpanScratch sc;
  bindScratch(sc, mvBuf + size_t(i) * 2 * kTier2Moves, kTier2Moves,
              dBuf + size_t(i) * 2 * kTier2Prims, pBuf + size_t(i) * 2 * kTier2Prims, kTier2Prims);
  evalOne(g, blank, pn, idx[i], sc, out, overflowIdx, overflowCount);
}

}  // namespace

struct CudaMeasureCore::State {
  MeasureView dv{};  // device pointers
  BlankShape blank;
  std::vector<void*> owned;
  // Per evaluate (grown as needed).
  double* pn = nullptr;
  MeasureResult* out = nullptr;
  uint32_t* idx1 = nullptr;  // tier-1 overflow
  uint32_t* idx2 = nullptr;  // tier-2 overflow
  unsigned int* counts = nullptr;
  size_t capacity = 0;
  uint32_t* mvBuf = nullptr;
  double* dBuf = nullptr;
  uint32_t* pBuf = nullptr;
  cudaEvent_t e0 = nullptr, e1 = nullptr;
  // Pinned host staging (grown as needed, kept between calls: no per-call allocation).
  double* hPn = nullptr;
  MeasureResult* hOut = nullptr;
  size_t hCapacity = 0;

  void freeHost() {
    cudaFreeHost(hPn);
    cudaFreeHost(hOut);
    hPn = nullptr;
    hOut = nullptr;
    hCapacity = 0;
  }

  void freeSamples() {
    cudaFree(pn);
    cudaFree(out);
    cudaFree(idx1);
    cudaFree(idx2);
    pn = nullptr;
    out = nullptr;
    idx1 = idx2 = nullptr;
    capacity = 0;
  }
};

CudaMeasureCore::CudaMeasureCore(const MeasureDeviceData& d) : st_(new State) {
  State& s = *st_;
  try {
    const MeasureView& h = d.view;
    s.dv = h;
    s.blank = d.blank;
    auto keep = [&](auto* p) {
      s.owned.push_back(const_cast<void*>(static_cast<const void*>(p)));
      return p;
    };
    s.dv.prims = keep(upload(h.prims, d.nPrims, "primitives"));
    s.dv.shapes = keep(upload(h.shapes, d.nShapes, "tool shapes"));
    s.dv.chunks = keep(upload(h.chunks, d.nChunks, "chunks"));
    s.dv.chunkStart = keep(upload(h.chunkStart, size_t(h.nMoves) + 1, "chunk starts"));
    s.dv.groups = keep(upload(h.groups, d.nGroups, "groups"));
    s.dv.groupStart = keep(upload(h.groupStart, size_t(h.nMoves) + 1, "group starts"));
    s.dv.shapeOfMove = keep(upload(h.shapeOfMove, size_t(h.nMoves), "move shapes"));
    s.dv.table = keep(upload(h.table, d.nTable, "brick table"));
    s.dv.movePool = keep(upload(h.movePool, d.nMovePool, "attribution pool"));
    s.dv.grid.table = s.dv.table;
    s.dv.grid.pool = keep(upload(h.grid.pool, d.nBytePool, "byte pool"));
    check(cudaMalloc(&s.counts, 2 * sizeof(unsigned int)), "counters");
    check(cudaEventCreate(&s.e0), "event");
    check(cudaEventCreate(&s.e1), "event");
  } catch (...) {
    for (void* p : s.owned) cudaFree(p);
    cudaFree(s.counts);
    delete st_;
    throw;
  }
}

CudaMeasureCore::~CudaMeasureCore() {
  State& s = *st_;
  for (void* p : s.owned) cudaFree(p);
  s.freeSamples();
  s.freeHost();
  cudaFree(s.counts);
  cudaFree(s.mvBuf);
  cudaFree(s.dBuf);
  cudaFree(s.pBuf);
  if (s.e0) cudaEventDestroy(s.e0);
  if (s.e1) cudaEventDestroy(s.e1);
  delete st_;
}

double* CudaMeasureCore::stage(size_t count) {
  State& s = *st_;
  if (s.hCapacity < count) {
    s.freeHost();
    void* a = nullptr;
    void* b = nullptr;
    check(cudaHostAlloc(&a, count * 6 * sizeof(double), cudaHostAllocDefault), "pinned samples");
    s.hPn = static_cast<double*>(a);
    check(cudaHostAlloc(&b, count * sizeof(MeasureResult), cudaHostAllocDefault),
          "pinned results");
    s.hOut = static_cast<MeasureResult*>(b);
    s.hCapacity = count;
  }
  return s.hPn;
}

const double* CudaMeasureCore::deviceSamples() const { return st_->pn; }
const MeasureResult* CudaMeasureCore::deviceResults() const { return st_->out; }

const MeasureResult* CudaMeasureCore::evaluateStaged(size_t count, std::vector<uint32_t>& hostIdx,
                                                     MeasureDeviceTiming* timing) {
  using Clock = std::chrono::steady_clock;
  State& s = *st_;
  MeasureDeviceTiming t;
  hostIdx.clear();
  if (count == 0) {
    if (timing) *timing = t;
    return s.hOut;
  }
  if (count > 0xffffffffull) throw std::runtime_error("CUDA measure: more than 2^32 samples");
  if (s.hCapacity < count) throw std::runtime_error("CUDA measure: samples not staged");
  const auto c0 = Clock::now();
  if (s.capacity < count) {
    s.freeSamples();
    check(cudaMalloc(&s.pn, count * 6 * sizeof(double)), "samples");
    check(cudaMalloc(&s.out, count * sizeof(MeasureResult)), "results");
    check(cudaMalloc(&s.idx1, count * sizeof(uint32_t)), "overflow list");
    check(cudaMalloc(&s.idx2, count * sizeof(uint32_t)), "overflow list");
    s.capacity = count;
  }
  check(cudaMemcpy(s.pn, s.hPn, count * 6 * sizeof(double), cudaMemcpyHostToDevice), "samples");
  check(cudaMemset(s.counts, 0, 2 * sizeof(unsigned int)), "counters");
  const auto c1 = Clock::now();

  const uint32_t n = uint32_t(count);
  check(cudaEventRecord(s.e0), "event");
  const int block = 128;
  tier1Kernel<<<(n + block - 1) / block, block>>>(s.dv, s.blank, s.pn, n, s.out, s.idx1, s.counts);
  check(cudaGetLastError(), "tier-1 kernel launch");
  unsigned int counts[2] = {0, 0};
  check(cudaMemcpy(counts, s.counts, sizeof(counts), cudaMemcpyDeviceToHost), "tier-1 kernel");
  t.tier2 = counts[0];
  if (counts[0] > 0) {
    if (!s.mvBuf) {
      check(cudaMalloc(&s.mvBuf, size_t(kTier2Chunk) * 2 * kTier2Moves * sizeof(uint32_t)),
            "tier-2 lists");
      check(cudaMalloc(&s.dBuf, size_t(kTier2Chunk) * 2 * kTier2Prims * sizeof(double)),
            "tier-2 lists");
      check(cudaMalloc(&s.pBuf, size_t(kTier2Chunk) * 2 * kTier2Prims * sizeof(uint32_t)),
            "tier-2 lists");
    }
    const int block2 = 64;
    for (uint32_t first = 0; first < counts[0]; first += kTier2Chunk) {
      const uint32_t m = std::min<uint32_t>(kTier2Chunk, counts[0] - first);
      tier2Kernel<<<(m + block2 - 1) / block2, block2>>>(s.dv, s.blank, s.pn, s.idx1 + first, m,
                                                         s.out, s.mvBuf, s.dBuf, s.pBuf, s.idx2,
                                                         s.counts + 1);
      check(cudaGetLastError(), "tier-2 kernel launch");
    }
  }
  check(cudaEventRecord(s.e1), "event");
  check(cudaEventSynchronize(s.e1), "measure kernels");
  float ms = 0;
  check(cudaEventElapsedTime(&ms, s.e0, s.e1), "event");
  t.kernelS = 1e-3 * ms;

  const auto c2 = Clock::now();
  check(cudaMemcpy(s.hOut, s.out, count * sizeof(MeasureResult), cudaMemcpyDeviceToHost),
        "results");
  check(cudaMemcpy(counts, s.counts, sizeof(counts), cudaMemcpyDeviceToHost), "counters");
  if (counts[1] > 0) {
    hostIdx.resize(counts[1]);
    check(cudaMemcpy(hostIdx.data(), s.idx2, hostIdx.size() * sizeof(uint32_t),
                     cudaMemcpyDeviceToHost),
          "overflow list");
  }
  t.host = counts[1];
  const auto c3 = Clock::now();
  t.uploadS = std::chrono::duration<double>(c1 - c0).count();
  t.downloadS = std::chrono::duration<double>(c3 - c2).count();
  if (timing) *timing = t;
  return s.hOut;
}

void CudaMeasureCore::evaluate(const double* pn, size_t count, MeasureResult* out,
                               uint8_t* hostNeeded, MeasureDeviceTiming* timing) {
  std::fill(hostNeeded, hostNeeded + count, uint8_t(0));
  if (count == 0) {
    if (timing) *timing = MeasureDeviceTiming{};
    return;
  }
  std::copy(pn, pn + 6 * count, stage(count));
  std::vector<uint32_t> left;
  const MeasureResult* r = evaluateStaged(count, left, timing);
  std::copy(r, r + count, out);
  for (const uint32_t i : left) hostNeeded[i] = 1;
}

}  // namespace voxcam::simulator::detail
