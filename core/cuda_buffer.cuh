#pragma once
// Minimal owning device buffers and the error check shared by the CUDA sources (.cu only):
// DeviceBuffer (fixed size, movable), GrowBuffer (device, grow-only: reused across calls so
// repeated casts, drops and updates allocate nothing), PinnedBuffer (page-locked host staging for
// async copies, grow-only), Stream. check() throws ResourceError when the device is out of
// memory and InternalError otherwise, both std::runtime_errors.
#include <cuda_runtime.h>

#include <string>
#include <utility>
#include <vector>

#include "core/errors.h"

namespace voxcam::cuda {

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
  DeviceBuffer(DeviceBuffer&& o) noexcept : d_(o.d_), n_(o.n_) { o.d_ = nullptr, o.n_ = 0; }
  DeviceBuffer& operator=(DeviceBuffer&& o) noexcept {
    std::swap(d_, o.d_);
    std::swap(n_, o.n_);
    return *this;
  }
  ~DeviceBuffer() {
    if (d_) cudaFree(d_);
  }
  void download(T* host) const {
    if (n_) check(cudaMemcpy(host, d_, n_ * sizeof(T), cudaMemcpyDeviceToHost), "download");
  }
  T* get() const { return d_; }
  size_t size() const { return n_; }
};

// Device memory that only grows: reserve(n) keeps the old block when it is large enough (its
// contents are not kept on growth).
template <typename T>
struct GrowBuffer {
  T* d_ = nullptr;
  size_t cap_ = 0;
  GrowBuffer() = default;
  GrowBuffer(const GrowBuffer&) = delete;
  GrowBuffer& operator=(const GrowBuffer&) = delete;
  ~GrowBuffer() {
    if (d_) cudaFree(d_);
  }
  T* reserve(size_t n) {
    if (n <= cap_) return d_;
    if (d_) cudaFree(d_);
    d_ = nullptr;
    cap_ = 0;
    const size_t want = n + n / 4;  // slack: a slightly larger next call reuses the block
    check(cudaMalloc(&d_, want * sizeof(T)), "cudaMalloc");
    cap_ = want;
    return d_;
  }
  // reserve(n) (at least one element, so the pointer is never null) and copy n from the host.
  T* upload(const T* host, size_t n) {
    T* d = reserve(n > 0 ? n : 1);
    if (n) check(cudaMemcpy(d, host, n * sizeof(T), cudaMemcpyHostToDevice), "upload");
    return d;
  }
  T* get() const { return d_; }
};

// Page-locked host memory that only grows (as GrowBuffer).
template <typename T>
struct PinnedBuffer {
  T* h_ = nullptr;
  size_t cap_ = 0;
  PinnedBuffer() = default;
  PinnedBuffer(const PinnedBuffer&) = delete;
  PinnedBuffer& operator=(const PinnedBuffer&) = delete;
  ~PinnedBuffer() {
    if (h_) cudaFreeHost(h_);
  }
  T* reserve(size_t n) {
    if (n <= cap_) return h_;
    if (h_) cudaFreeHost(h_);
    h_ = nullptr;
    cap_ = 0;
    const size_t want = n + n / 4;
    check(cudaMallocHost(&h_, want * sizeof(T)), "cudaMallocHost");
    cap_ = want;
    return h_;
  }
  T* get() const { return h_; }
};

// An owned non-blocking stream.
struct Stream {
  cudaStream_t s_ = nullptr;
  Stream() { check(cudaStreamCreateWithFlags(&s_, cudaStreamNonBlocking), "cudaStreamCreate"); }
  Stream(const Stream&) = delete;
  Stream& operator=(const Stream&) = delete;
  ~Stream() {
    if (s_) cudaStreamDestroy(s_);
  }
  cudaStream_t get() const { return s_; }
};

}  // namespace voxcam::cuda
