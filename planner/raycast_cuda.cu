// CUDA twin of castHeightMap (machining_plane.cpp): one thread per ray, the same
// detail::castDown as the CPU loop. The grid is uploaded once into a DeviceSdfGrid; its column
// skip table (topBricks) is built on the device from the uploaded brick table.
#include "planner/cuda_buffer.cuh"
#include "planner/machining_plane.h"
#include "planner/raycast_device.h"
#include "planner/raycast_impl.h"

namespace voxcam::planner {

namespace {
__global__ void castKernel(SdfGridView g, const int* top, double ox, double oy, double s, int nx,
                           int ny, double zTop, double zBottom, float* out) {
  const long long n = blockIdx.x * (long long)blockDim.x + threadIdx.x;
  if (n >= (long long)nx * ny) return;
  const int i = int(n % nx), j = int(n / nx);
  out[n] = detail::castDown(g, top, ox + s * i, oy + s * j, zTop, zBottom);
}

// topBricks (machining_plane.cpp) per brick column: the highest brick layer not outside, or -1.
__global__ void topKernel(const uint32_t* table, int bx, int by, int bz, int* top) {
  const long long c = blockIdx.x * (long long)blockDim.x + threadIdx.x;
  if (c >= (long long)bx * by) return;
  int t = -1;
  for (int k = bz - 1; k >= 0; --k)
    if (table[c + (long long)bx * by * k] != kSdfBrickOutside) {
      t = k;
      break;
    }
  top[c] = t;
}
}  // namespace

struct DeviceSdfGrid::Impl {
  cuda::DeviceBuffer<uint32_t> table;
  cuda::DeviceBuffer<uint8_t> pool;
  cuda::DeviceBuffer<int> top;
  SdfGridView view;
  GridSpec spec;
  explicit Impl(const SdfGrid& g)
      : table(g.table()),
        pool(g.pool()),
        top(size_t(g.brickDims().x()) * size_t(g.brickDims().y())),
        spec(g.spec()) {
    view = g.view();
    view.table = table.get();
    view.pool = pool.get();
    const Vec3i bd = g.brickDims();
    const long long nc = (long long)bd.x() * bd.y();
    if (nc > 0) {
      topKernel<<<unsigned((nc + 255) / 256), 256>>>(table.get(), bd.x(), bd.y(), bd.z(),
                                                     top.get());
      cuda::check(cudaGetLastError(), "raycast skip table");
    }
  }
};

DeviceSdfGrid::DeviceSdfGrid(const SdfGrid& grid) : impl_(std::make_unique<Impl>(grid)) {}
DeviceSdfGrid::~DeviceSdfGrid() = default;

HeightMap DeviceSdfGrid::cast(const MachiningPlane& plane, const HeightMap& layout,
                              const RaycastOptions& opts) const {
  if ((plane.n - Vec3d::UnitZ()).norm() > 1e-12)
    throw NotImplementedError("height maps are built for the 3-axis plane (normal +z) only");
  HeightMap out = layout;
  const double zTop = plane.p0.z();
  const double zBottom =
      opts.maxDepth >= 0 ? zTop - opts.maxDepth : impl_->spec.origin.z() - impl_->spec.voxel;
  // Same world positions as HeightMap::position: origin + spacing·(i, j).
  const long long n = (long long)out.nx * out.ny;
  if (n > 0) {
    cuda::DeviceBuffer<float> dOut(out.z.size());
    castKernel<<<unsigned((n + 255) / 256), 256>>>(impl_->view, impl_->top.get(), out.origin.x(),
                                                   out.origin.y(), out.spacing, out.nx, out.ny,
                                                   zTop, zBottom, dOut.get());
    cuda::check(cudaGetLastError(), "raycast kernel");
    dOut.download(out.z.data());  // synchronous: also reports a failed kernel
  }
  return out;
}

HeightMap castHeightMapCuda(const SdfGrid& grid, const MachiningPlane& plane,
                            const HeightMap& layout, const RaycastOptions& opts) {
  if ((plane.n - Vec3d::UnitZ()).norm() > 1e-12)
    throw NotImplementedError("height maps are built for the 3-axis plane (normal +z) only");
  const DeviceSdfGrid d(grid);
  return d.cast(plane, layout, opts);
}

}  // namespace voxcam::planner
