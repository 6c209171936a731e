// CUDA twin of castHeightMap (machining_plane.cpp): one thread per ray, the same
// detail::castDown as the CPU loop. The grid is uploaded once into a DeviceSdfGrid; its column
// skip table (topBricks) is built on the device from the uploaded brick table. A grid the CUDA
// voxelizer made still has its bytes on the device (SdfGrid::deviceCopy): nothing is uploaded. A
// cast launches 32 × 8 ray tiles (neighbouring rays read the same bricks, so a block's reads share
// cache lines) on the grid's own stream into a reused output buffer: no allocation per cast once
// warm.
#include <mutex>

#include "core/cuda_buffer.cuh"
#include "core/cuda_steps.h"
#include "planner/machining_plane.h"
#include "planner/raycast_device.h"
#include "planner/raycast_impl.h"

namespace voxcam::planner {

namespace {
constexpr int kTileX = 32, kTileY = 8;

__global__ void castKernel(SdfGridView g, const int* __restrict__ top, double ox, double oy,
                           double s, int nx, int ny, double zTop, double zBottom,
                           float* __restrict__ out) {
  const int i = blockIdx.x * kTileX + threadIdx.x, j = blockIdx.y * kTileY + threadIdx.y;
  if (i >= nx || j >= ny) return;
  out[i + (long long)nx * j] = detail::castDown(g, top, ox + s * i, oy + s * j, zTop, zBottom);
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
  cuda::Stream stream;
  cudasteps::Timer timer;  // first, so that its first mark precedes the uploads
  // The grid's own device copy where it has one (the CUDA voxelizer's result), else an upload.
  std::shared_ptr<const SdfGridDeviceCopy> resident;
  cuda::DeviceBuffer<uint32_t> table;
  cuda::DeviceBuffer<uint8_t> pool;
  cuda::DeviceBuffer<int> top;
  SdfGridView view;
  GridSpec spec;
  std::mutex mu;                // casts on one grid share the output buffer: one at a time
  cuda::GrowBuffer<float> out;  // the last cast's heights
  explicit Impl(const SdfGrid& g)
      : resident(g.deviceCopy()),
        table(resident ? nullptr : g.table().data(), resident ? 0 : g.table().size()),
        pool(resident ? nullptr : g.pool().data(), resident ? 0 : g.pool().size()),
        top(size_t(g.brickDims().x()) * size_t(g.brickDims().y())),
        spec(g.spec()) {
    timer.mark(resident ? "grid resident" : "upload grid");
    // A device-only grid (SdfGrid::onDeviceOnly) has no host bytes: only its device view.
    view = resident ? g.deviceView()
                    : SdfGrid::makeView(g.spec(), g.brickDims(), table.get(), pool.get());
    const Vec3i bd = g.brickDims();
    const long long nc = (long long)bd.x() * bd.y();
    if (nc > 0) {
      topKernel<<<unsigned((nc + 255) / 256), 256>>>(view.table, bd.x(), bd.y(), bd.z(), top.get());
      cuda::check(cudaGetLastError(), "raycast skip table");
    }
    // The uploads and the skip table ran on the legacy stream; casts run on `stream`, which does
    // not wait for it.
    cuda::check(cudaDeviceSynchronize(), "raycast skip table");
    timer.mark("skip table");
    timer.finish();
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
  if (n <= 0) return out;
  const std::lock_guard<std::mutex> lock(impl_->mu);
  const cudaStream_t st = impl_->stream.get();
  cudasteps::Timer timer(st);
  float* d = impl_->out.reserve(size_t(n));
  const dim3 block(kTileX, kTileY);
  const dim3 grid(unsigned((out.nx + kTileX - 1) / kTileX),
                  unsigned((out.ny + kTileY - 1) / kTileY));
  if (grid.y > 65535)
    throw ResourceError("ray grid too tall for one CUDA launch; use --backend cpu");
  castKernel<<<grid, block, 0, st>>>(impl_->view, impl_->top.get(), out.origin.x(), out.origin.y(),
                                     out.spacing, out.nx, out.ny, zTop, zBottom, d);
  cuda::check(cudaGetLastError(), "raycast kernel");
  timer.mark("kernel");
  cuda::check(
      cudaMemcpyAsync(out.z.data(), d, size_t(n) * sizeof(float), cudaMemcpyDeviceToHost, st),
      "download");
  cuda::check(cudaStreamSynchronize(st), "raycast kernel");  // also reports a failed kernel
  timer.mark("download");
  timer.finish();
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
