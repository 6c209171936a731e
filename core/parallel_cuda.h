#pragma once
// Host-side entry points of parallel_cuda.cu, declared without any CUDA header so plain C++ can
// call them. Only defined (and only called) when VOXCAM_HAVE_CUDA.
#include <string>

namespace voxcam::detail {

int cudaDeviceCountOrZero();     // cudaGetDeviceCount; any error (no driver, no device) gives 0
std::string cudaDeviceNameOf(int device);

}  // namespace voxcam::detail
