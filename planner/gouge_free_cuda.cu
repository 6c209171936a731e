// CUDA twin of dropPoints / stampPoints (gouge_free.cpp): one thread per CL point, the same
// detail::dropZ; lattice indices and the final max with floor and depth limit stay on the host so
// both backends compute them identically.
#include <cmath>

#include "planner/cuda_buffer.cuh"
#include "planner/gouge_free.h"

namespace voxcam::planner {

namespace {

struct DeviceDrop {
  cuda::DeviceBuffer<float> map;
  cuda::DeviceBuffer<int> setStart;
  cuda::DeviceBuffer<detail::KernelRow> rows;
  cuda::DeviceBuffer<float> h;
  detail::DropView view;
  explicit DeviceDrop(const DropMap& m)
      : map(m.padded()), setStart(m.kernel().setStart), rows(m.kernel().rows), h(m.kernel().h) {
    view = m.view();
    view.map = map.get();
    view.setStart = setStart.get();
    view.rows = rows.get();
    view.h = h.get();
  }
};

__global__ void dropKernel(detail::DropView v, const long long* ab, long long n, float* z) {
  const long long k = blockIdx.x * (long long)blockDim.x + threadIdx.x;
  if (k >= n) return;
  z[k] = detail::dropZ(v, ab[2 * k], ab[2 * k + 1]);
}

__device__ void atomicMinFloat(float* addr, float value) {
  int* a = reinterpret_cast<int*>(addr);
  int old = *a;
  while (value < __int_as_float(old)) {
    const int prev = atomicCAS(a, old, __float_as_int(value));
    if (prev == old) break;
    old = prev;
  }
}

__global__ void stampKernel(detail::DropView v, float* map, const long long* ab, const float* z,
                            long long n) {
  const long long k = blockIdx.x * (long long)blockDim.x + threadIdx.x;
  if (k >= n) return;
  const long long a = ab[2 * k], b = ab[2 * k + 1];
  const long long ci = detail::floorDiv(a, v.sub), cj = detail::floorDiv(b, v.sub);
  if (!detail::insideMargin(v, ci, cj)) return;
  const int f = int(a - ci * v.sub) + v.sub * int(b - cj * v.sub);
  for (int r = v.setStart[f]; r < v.setStart[f + 1]; ++r) {
    const detail::KernelRow row = v.rows[r];
    float* hp = map + (cj + v.pad + row.dj) * v.pitch + (ci + v.pad + row.i0);
    for (int q = 0; q < row.n; ++q) atomicMinFloat(hp + q, z[k] + v.h[row.off + q]);
  }
}

std::vector<float> dropOnDevice(const DropMap& m, const cuda::DeviceBuffer<long long>& ab, size_t n) {
  DeviceDrop d(m);
  cuda::DeviceBuffer<float> z(n);
  if (n) {
    dropKernel<<<unsigned((n + 255) / 256), 256>>>(d.view, ab.get(), (long long)n, z.get());
    cuda::check(cudaGetLastError(), "gouge-free kernel");
    cuda::check(cudaDeviceSynchronize(), "gouge-free kernel");
  }
  std::vector<float> out(n);
  z.download(out.data());
  return out;
}

}  // namespace

void dropPointsCuda(const DropRequest& req, std::vector<Vec3d>& pts) {
  const std::vector<long long> ab = detail::latticeIndices(*req.part, pts);
  cuda::DeviceBuffer<long long> dab(ab);
  const std::vector<float> zp = dropOnDevice(*req.part, dab, pts.size());
  const bool limit = req.blank && std::isfinite(req.depthOfCut);
  std::vector<float> zb;
  if (limit) zb = dropOnDevice(*req.blank, dab, pts.size());
  detail::finishDrops(req, ab, zp.data(), limit ? zb.data() : nullptr, pts);
}

void stampPointsCuda(DropMap& blank, const std::vector<Vec3d>& pts) {
  if (pts.empty()) return;
  const std::vector<long long> ab = detail::latticeIndices(blank, pts);
  std::vector<float> z(pts.size());
  for (size_t k = 0; k < pts.size(); ++k) z[k] = float(pts[k].z());
  DeviceDrop d(blank);
  cuda::DeviceBuffer<long long> dab(ab);
  cuda::DeviceBuffer<float> dz(z);
  stampKernel<<<unsigned((pts.size() + 255) / 256), 256>>>(d.view, d.map.get(), dab.get(), dz.get(),
                                                             (long long)pts.size());
  cuda::check(cudaGetLastError(), "stamp kernel");
  cuda::check(cudaDeviceSynchronize(), "stamp kernel");
  d.map.download(blank.padded().data());
}

}  // namespace voxcam::planner
