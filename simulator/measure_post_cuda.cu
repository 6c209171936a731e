// Device passes after the measurement's per-sample kernels (measure_post_cuda.h): the residual
// check's pre-filter on the part's BVH (measure_bvh.h), compacted into an index list so the host
// reads only the few flagged samples.
#include <cuda_runtime.h>

#include <algorithm>
#include <stdexcept>
#include <string>
#include <vector>

#include "simulator/measure_post_cuda.h"

namespace voxcam::simulator::detail {

namespace {

void check(cudaError_t e, const char* what) {
  if (e != cudaSuccess)
    throw std::runtime_error(std::string("CUDA ") + what + ": " + cudaGetErrorString(e));
}

__global__ void residualFlagKernel(const BvhNode* nodes, const double* tri, const double* pn,
                                   const MeasureResult* out, uint32_t n, double from, double tol,
                                   double margin, uint32_t* idx, unsigned int* count) {
  const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= n) return;
  const double T = out[i].deviation;
  if (!(T > from)) return;
  const double* s = pn + 6 * size_t(i);
  // q = p + T·n as the host forms it (Eigen: per component p + T·n, no FMA in this file).
  const double q[3] = {s[0] + T * s[3], s[1] + T * s[4], s[2] + T * s[5]};
  if (anyTriangleWithin(nodes, tri, q, T - tol + margin)) idx[atomicAdd(count, 1u)] = i;
}

}  // namespace

struct CudaMeasurePost::State {
  BvhNode* nodes = nullptr;
  double* tri = nullptr;
  uint32_t* idx = nullptr;
  size_t capacity = 0;
  unsigned int* count = nullptr;
  cudaEvent_t e0 = nullptr, e1 = nullptr;
};

CudaMeasurePost::CudaMeasurePost(const PartBvh& bvh) : st_(new State) {
  State& s = *st_;
  try {
    if (bvh.nodes.empty()) throw std::runtime_error("CUDA measure: empty part BVH");
    check(cudaMalloc(&s.nodes, bvh.nodes.size() * sizeof(BvhNode)), "part BVH");
    check(cudaMemcpy(s.nodes, bvh.nodes.data(), bvh.nodes.size() * sizeof(BvhNode),
                     cudaMemcpyHostToDevice),
          "part BVH");
    check(cudaMalloc(&s.tri, std::max<size_t>(bvh.tri.size(), 1) * sizeof(double)), "part BVH");
    check(cudaMemcpy(s.tri, bvh.tri.data(), bvh.tri.size() * sizeof(double),
                     cudaMemcpyHostToDevice),
          "part BVH");
    check(cudaMalloc(&s.count, sizeof(unsigned int)), "counter");
    check(cudaEventCreate(&s.e0), "event");
    check(cudaEventCreate(&s.e1), "event");
  } catch (...) {
    cudaFree(s.nodes);
    cudaFree(s.tri);
    cudaFree(s.count);
    if (s.e0) cudaEventDestroy(s.e0);
    delete st_;
    throw;
  }
}

CudaMeasurePost::~CudaMeasurePost() {
  State& s = *st_;
  cudaFree(s.nodes);
  cudaFree(s.tri);
  cudaFree(s.idx);
  cudaFree(s.count);
  if (s.e0) cudaEventDestroy(s.e0);
  if (s.e1) cudaEventDestroy(s.e1);
  delete st_;
}

void CudaMeasurePost::residualFlags(const double* dPn, const MeasureResult* dOut, size_t count,
                                    double from, double tol, double margin,
                                    std::vector<uint32_t>& flagged, double* kernelSeconds) {
  State& s = *st_;
  if (kernelSeconds) *kernelSeconds = 0;
  if (count == 0) return;
  if (s.capacity < count) {
    cudaFree(s.idx);
    s.idx = nullptr;
    s.capacity = 0;
    check(cudaMalloc(&s.idx, count * sizeof(uint32_t)), "flag list");
    s.capacity = count;
  }
  check(cudaMemset(s.count, 0, sizeof(unsigned int)), "counter");
  check(cudaEventRecord(s.e0), "event");
  const int block = 128;
  const uint32_t n = uint32_t(count);
  residualFlagKernel<<<(n + block - 1) / block, block>>>(s.nodes, s.tri, dPn, dOut, n, from, tol,
                                                         margin, s.idx, s.count);
  check(cudaGetLastError(), "residual filter launch");
  check(cudaEventRecord(s.e1), "event");
  unsigned int k = 0;
  check(cudaMemcpy(&k, s.count, sizeof(k), cudaMemcpyDeviceToHost), "residual filter");
  float ms = 0;
  check(cudaEventElapsedTime(&ms, s.e0, s.e1), "event");
  if (kernelSeconds) *kernelSeconds = 1e-3 * ms;
  const size_t first = flagged.size();
  flagged.resize(first + k);
  if (k > 0)
    check(cudaMemcpy(flagged.data() + first, s.idx, k * sizeof(uint32_t), cudaMemcpyDeviceToHost),
          "flag list");
  std::sort(flagged.begin() + std::ptrdiff_t(first), flagged.end());
}

}  // namespace voxcam::simulator::detail
