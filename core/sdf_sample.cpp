#include "core/sdf_sample.h"

#ifdef VOXCAM_HAVE_CUDA
#include "core/sdf_sample_cuda.h"
#endif

namespace voxcam {

std::vector<float> sampleBatch(const SdfGrid& grid, const std::vector<Vec3d>& points,
                               Backend backend) {
  Backend b = backend;
  if (b == Backend::Auto && points.size() < kSampleBatchGpuMin) b = Backend::Cpu;
  b = resolveBackend(b);
  std::vector<float> out(points.size());
  if (points.empty()) return out;
  const SdfGridView v = grid.view();
#ifdef VOXCAM_HAVE_CUDA
  if (b == Backend::Cuda) {
    // Vec3d is three packed doubles (Eigen does not pad fixed 3-vectors), so the array is xyz…
    static_assert(sizeof(Vec3d) == 3 * sizeof(double));
    detail::sampleBatchCuda(v, grid.table().size(), grid.pool().size(), points[0].data(),
                            points.size(), out.data());
    return out;
  }
#endif
  const int64_t n = int64_t(points.size());
  parallelFor(
      n, [&](int64_t i) { out[i] = v.sample(points[i].x(), points[i].y(), points[i].z()); },
      4096);
  return out;
}

}  // namespace voxcam
