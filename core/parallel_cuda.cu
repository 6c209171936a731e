// CUDA device query behind parallel.cpp (compiled only when VOXCAM_HAVE_CUDA).
#include <cuda_runtime.h>

#include "core/parallel_cuda.h"

namespace voxcam::detail {

int cudaDeviceCountOrZero() {
  int n = 0;
  if (cudaGetDeviceCount(&n) != cudaSuccess) {
    cudaGetLastError();  // clear the sticky error so later calls start clean
    return 0;
  }
  return n;
}

std::string cudaDeviceNameOf(int device) {
  cudaDeviceProp prop{};
  if (cudaGetDeviceProperties(&prop, device) != cudaSuccess) {
    cudaGetLastError();
    return {};
  }
  return prop.name;
}

}  // namespace voxcam::detail
