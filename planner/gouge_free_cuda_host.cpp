// Host loops of the CUDA gouge-free update (see gouge_free_cuda_host.h).
#include "planner/gouge_free_cuda_host.h"

#include <algorithm>

#include "core/parallel.h"

namespace voxcam::planner::detail {

void latticeIndicesPacked(const DropMap& m, const std::vector<Vec3d>& pts, LatticeBuffer& ab,
                          int32_t* ab32) {
  ab.resize(2 * pts.size());
  parallelFor(
      int64_t(pts.size()),
      [&](int64_t k) {
        long long a, b;
        m.latticeOf(pts[size_t(k)].x(), pts[size_t(k)].y(), a, b);
        ab[2 * k] = a;
        ab[2 * k + 1] = b;
        ab32[2 * k] = int32_t(std::clamp(a, -kLatticeClamp, kLatticeClamp));
        ab32[2 * k + 1] = int32_t(std::clamp(b, -kLatticeClamp, kLatticeClamp));
      },
      4096);
}

}  // namespace voxcam::planner::detail
