// CUDA twin of castHeightMap (machining_plane.cpp): one thread per ray, the same
// detail::castDown as the CPU loop.
#include "planner/cuda_buffer.cuh"
#include "planner/machining_plane.h"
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
}  // namespace

HeightMap castHeightMapCuda(const SdfGrid& grid, const MachiningPlane& plane,
                            const HeightMap& layout, const RaycastOptions& opts) {
  if ((plane.n - Vec3d::UnitZ()).norm() > 1e-12)
    throw NotImplementedError("height maps are built for the 3-axis plane (normal +z) only");
  HeightMap out = layout;
  const std::vector<int> top = topBricks(grid);
  cuda::DeviceBuffer<uint32_t> table(grid.table());
  cuda::DeviceBuffer<uint8_t> pool(grid.pool());
  cuda::DeviceBuffer<int> dTop(top);
  cuda::DeviceBuffer<float> dOut(out.z.size());
  SdfGridView v = grid.view();
  v.table = table.get();
  v.pool = pool.get();
  const double zTop = plane.p0.z();
  const double zBottom =
      opts.maxDepth >= 0 ? zTop - opts.maxDepth : grid.spec().origin.z() - grid.spec().voxel;
  // Same world positions as HeightMap::position: origin + spacing·(i, j).
  const long long n = (long long)out.nx * out.ny;
  if (n > 0) {
    castKernel<<<unsigned((n + 255) / 256), 256>>>(v, dTop.get(), out.origin.x(), out.origin.y(),
                                                    out.spacing, out.nx, out.ny, zTop, zBottom,
                                                    dOut.get());
    cuda::check(cudaGetLastError(), "raycast kernel");
    cuda::check(cudaDeviceSynchronize(), "raycast kernel");
  }
  dOut.download(out.z.data());
  return out;
}

}  // namespace voxcam::planner
