#pragma once
// Host entry point of sdf_sample_cuda.cu, free of CUDA headers. Only when VOXCAM_HAVE_CUDA.
#include <cstddef>

#include "core/sdf_grid_view.h"

namespace voxcam::detail {

// `view` points at host memory (table of tableSize tags, pool of poolSize bytes); xyz holds n
// points as x,y,z doubles; writes n floats to out. Throws ResourceError / InternalError.
void sampleBatchCuda(const SdfGridView& view, size_t tableSize, size_t poolSize,
                     const double* xyz, size_t n, float* out);

}  // namespace voxcam::detail
