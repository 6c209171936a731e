#pragma once
// Batch trilinear sampling of an SdfGrid on the CPU (OpenMP) or the GPU. Both backends call the
// same SdfGridView::sample, so their results agree to float rounding. It is also the smallest
// end-to-end proof of the CUDA path (upload, kernel, download) and of the device bundle.
#include <vector>

#include "core/parallel.h"
#include "core/sdf_grid.h"

namespace voxcam {

// Byte value (0..255, trilinear) at each world point (mm). Backend::Auto picks CUDA when a device
// is present and the batch is large enough to pay for the upload; forced Cuda without a device
// throws UsageError; a failed device allocation throws ResourceError.
std::vector<float> sampleBatch(const SdfGrid& grid, const std::vector<Vec3d>& points,
                               Backend backend = Backend::Auto);

// Batches smaller than this stay on the CPU under Backend::Auto (upload dominates below it).
constexpr size_t kSampleBatchGpuMin = size_t(1) << 16;

}  // namespace voxcam
