#pragma once
// Minimal owning device buffer and error check for the planner's kernels (CUDA sources only).
#include <cuda_runtime.h>

#include <string>
#include <vector>

#include "core/errors.h"

namespace voxcam::planner::cuda {

inline void check(cudaError_t e, const char* what) {
  if (e == cudaSuccess) return;
  if (e == cudaErrorMemoryAllocation)
    throw ResourceError(std::string(what) + ": out of GPU memory");
  throw InternalError(std::string(what) + ": " + cudaGetErrorString(e));
}

template <typename T>
struct DeviceBuffer {
  T* d_ = nullptr;
  size_t n_ = 0;
  DeviceBuffer() = default;
  explicit DeviceBuffer(size_t n) : n_(n) {
    if (n) check(cudaMalloc(&d_, n * sizeof(T)), "cudaMalloc");
  }
  DeviceBuffer(const T* host, size_t n) : DeviceBuffer(n) {
    if (n) check(cudaMemcpy(d_, host, n * sizeof(T), cudaMemcpyHostToDevice), "upload");
  }
  explicit DeviceBuffer(const std::vector<T>& v) : DeviceBuffer(v.data(), v.size()) {}
  DeviceBuffer(const DeviceBuffer&) = delete;
  DeviceBuffer& operator=(const DeviceBuffer&) = delete;
  ~DeviceBuffer() {
    if (d_) cudaFree(d_);
  }
  void download(T* host) const {
    if (n_) check(cudaMemcpy(host, d_, n_ * sizeof(T), cudaMemcpyDeviceToHost), "download");
  }
  T* get() const { return d_; }
};

}  // namespace voxcam::planner::cuda
