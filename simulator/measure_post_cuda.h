#pragma once
// Host entry of measure_post_cuda.cu (no CUDA headers): the device passes after the per-sample
// kernels of measure_cuda.cu, on their device-resident samples and results. Only when
// VOXCAM_HAVE_CUDA.
//
// residualFlags: the pre-filter of the host's residual check (measure.cpp, correctResidual). The
// host corrects a reading T only where T > `from` and g(T) = T − dPart(p + T·n) > tol, i.e. where
// the part comes nearer than T − tol to p + T·n. The device flags exactly the samples where some
// part triangle lies within T − tol + margin of that point (measure_bvh.h, conservative: a
// degenerate triangle or a NaN counts as near); the host asks CGAL only for those, so every
// correction the host would make is still made, by the same code, and unflagged samples keep T.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "simulator/measure_bvh.h"
#include "simulator/measure_impl.h"

namespace voxcam::simulator::detail {

class CudaMeasurePost {
 public:
  // Uploads the part's BVH (throws std::runtime_error on a CUDA error).
  explicit CudaMeasurePost(const PartBvh& bvh);
  ~CudaMeasurePost();
  CudaMeasurePost(const CudaMeasurePost&) = delete;
  CudaMeasurePost& operator=(const CudaMeasurePost&) = delete;

  // dPn / dOut: device samples (6 doubles each) and their results (CudaMeasureCore). Appends to
  // `flagged` the indices of the samples that need the host's residual check, ascending.
  // *kernelSeconds: the device time of the pass (CUDA events).
  void residualFlags(const double* dPn, const MeasureResult* dOut, size_t count, double from,
                     double tol, double margin, std::vector<uint32_t>& flagged,
                     double* kernelSeconds);

 private:
  struct State;
  State* st_;
};

}  // namespace voxcam::simulator::detail
