// CUDA twin of sdf_sample.cpp: one thread per point calling the shared SdfGridView::sample.
#include <cuda_runtime.h>

#include <string>

#include "core/errors.h"
#include "core/sdf_sample_cuda.h"

namespace voxcam::detail {

namespace {

void check(cudaError_t e, const char* what) {
  if (e == cudaSuccess) return;
  cudaGetLastError();
  const std::string msg = std::string(what) + ": " + cudaGetErrorString(e);
  if (e == cudaErrorMemoryAllocation) throw ResourceError(msg, "cuda");
  throw InternalError(msg, "cuda");
}

// Owns one device allocation (d_ pointer); freed on every path, exceptions included.
template <typename T>
struct DeviceBuffer {
  T* d_ = nullptr;
  explicit DeviceBuffer(size_t n) {
    check(cudaMalloc(reinterpret_cast<void**>(&d_), (n == 0 ? 1 : n) * sizeof(T)), "cudaMalloc");
  }
  ~DeviceBuffer() { cudaFree(d_); }
  DeviceBuffer(const DeviceBuffer&) = delete;
  DeviceBuffer& operator=(const DeviceBuffer&) = delete;
  void upload(const T* h, size_t n) {
    if (n) check(cudaMemcpy(d_, h, n * sizeof(T), cudaMemcpyHostToDevice), "upload");
  }
  void download(T* h, size_t n) const {
    if (n) check(cudaMemcpy(h, d_, n * sizeof(T), cudaMemcpyDeviceToHost), "download");
  }
};

__global__ void sampleKernel(SdfGridView v, const double* __restrict__ xyz, size_t n,
                             float* __restrict__ out) {
  const size_t i = size_t(blockIdx.x) * blockDim.x + threadIdx.x;
  if (i >= n) return;
  out[i] = v.sample(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
}

}  // namespace

void sampleBatchCuda(const SdfGridView& view, size_t tableSize, size_t poolSize,
                     const double* xyz, size_t n, float* out) {
  DeviceBuffer<uint32_t> d_table(tableSize);
  DeviceBuffer<uint8_t> d_pool(poolSize);
  DeviceBuffer<double> d_xyz(3 * n);
  DeviceBuffer<float> d_out(n);
  d_table.upload(view.table, tableSize);
  d_pool.upload(view.pool, poolSize);
  d_xyz.upload(xyz, 3 * n);
  SdfGridView dv = view;
  dv.table = d_table.d_;
  dv.pool = d_pool.d_;
  constexpr int kThreads = 256;
  const unsigned blocks = unsigned((n + kThreads - 1) / kThreads);
  sampleKernel<<<blocks, kThreads>>>(dv, d_xyz.d_, n, d_out.d_);
  check(cudaGetLastError(), "sampleKernel launch");
  check(cudaDeviceSynchronize(), "sampleKernel");
  d_out.download(out, n);
}

}  // namespace voxcam::detail
