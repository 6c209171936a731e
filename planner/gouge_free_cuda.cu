// CUDA twin of dropPoints / stampPoints (gouge_free.cpp): one thread per CL point, the same
// detail::dropZ; lattice indices and the final max with floor and depth limit stay on the host
// (OpenMP, gouge_free_cuda_host.cpp / gouge_free.cpp) so both backends compute them identically.
// The update reuses one workspace across calls (stream, device buffers, pinned staging): a call
// allocates nothing once warm, sends 8 bytes per point (32-bit lattice indices) and reads back 4
// (8 with a blank), and computes the part and blank drops in one launch.
#include <algorithm>
#include <climits>
#include <cmath>
#include <mutex>

#include "core/cuda_buffer.cuh"
#include "core/cuda_steps.h"
#include "planner/gouge_free.h"
#include "planner/gouge_free_cuda_host.h"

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

// Part drop and, when `both`, blank drop of point k; z holds n part values then n blank values.
__global__ void dropKernel(detail::DropView part, detail::DropView blank, bool both,
                           const int2* __restrict__ ab, long long n, float* __restrict__ z) {
  const long long k = blockIdx.x * (long long)blockDim.x + threadIdx.x;
  if (k >= n) return;
  const int2 q = ab[k];
  z[k] = detail::dropZ(part, q.x, q.y);
  if (both) z[n + k] = detail::dropZ(blank, q.x, q.y);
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

// A DropMap's arrays in reused device buffers.
struct DeviceMap {
  cuda::GrowBuffer<float> map;
  cuda::GrowBuffer<int> setStart;
  cuda::GrowBuffer<detail::KernelRow> rows;
  cuda::GrowBuffer<float> h;
  detail::DropView view;
};

template <typename T>
T* uploadAsync(cuda::GrowBuffer<T>& buf, const std::vector<T>& v, cudaStream_t st) {
  T* d = buf.reserve(v.size());
  if (!v.empty())
    cuda::check(cudaMemcpyAsync(d, v.data(), v.size() * sizeof(T), cudaMemcpyHostToDevice, st),
                "upload");
  return d;
}

void uploadMap(DeviceMap& dm, const DropMap& m, cudaStream_t st) {
  dm.view = m.view();
  const long long extent = (long long)std::max(dm.view.nx, dm.view.ny) + 2LL * dm.view.pad;
  if (extent * dm.view.sub >= detail::kLatticeClamp / 2)
    throw ResourceError("gouge-free update on CUDA: the height map is too large for 32-bit lattice "
                        "indices; use --backend cpu");
  dm.view.map = uploadAsync(dm.map, m.padded(), st);
  dm.view.setStart = uploadAsync(dm.setStart, m.kernel().setStart, st);
  dm.view.rows = uploadAsync(dm.rows, m.kernel().rows, st);
  dm.view.h = uploadAsync(dm.h, m.kernel().h, st);
}

// Reused by every update (one at a time): freed at exit, before the CUDA runtime's own teardown
// (constructed after it), so leak checks stay clean.
struct Workspace {
  std::mutex mu;
  cuda::Stream stream;
  DeviceMap part, blank;
  cuda::GrowBuffer<int2> ab;
  cuda::GrowBuffer<float> z;
  cuda::PinnedBuffer<int32_t> hab;
  cuda::PinnedBuffer<float> hz;
};

Workspace& workspace() {
  static Workspace w;
  return w;
}

}  // namespace

void dropPointsCuda(const DropRequest& req, std::vector<Vec3d>& pts) {
  const size_t n = pts.size();
  if (n == 0) return;
  const bool limit = req.blank && std::isfinite(req.depthOfCut);
  Workspace& w = workspace();
  const std::lock_guard<std::mutex> lock(w.mu);
  const cudaStream_t st = w.stream.get();
  cudasteps::Timer timer(st);
  uploadMap(w.part, *req.part, st);
  if (limit) uploadMap(w.blank, *req.blank, st);
  timer.mark("upload maps");
  detail::LatticeBuffer ab;
  int32_t* hab = w.hab.reserve(2 * n);
  detail::latticeIndicesPacked(*req.part, pts, ab, hab);
  timer.mark("host lattice");
  int2* dab = w.ab.reserve(n);
  float* dz = w.z.reserve(limit ? 2 * n : n);
  cuda::check(cudaMemcpyAsync(dab, hab, n * sizeof(int2), cudaMemcpyHostToDevice, st), "upload");
  timer.mark("upload points");
  constexpr int kThreads = 256;
  dropKernel<<<unsigned((n + kThreads - 1) / kThreads), kThreads, 0, st>>>(
      w.part.view, limit ? w.blank.view : w.part.view, limit, dab, (long long)n, dz);
  cuda::check(cudaGetLastError(), "gouge-free kernel");
  timer.mark("kernel");
  const size_t nz = limit ? 2 * n : n;
  float* hz = w.hz.reserve(nz);
  cuda::check(cudaMemcpyAsync(hz, dz, nz * sizeof(float), cudaMemcpyDeviceToHost, st), "download");
  cuda::check(cudaStreamSynchronize(st), "gouge-free kernel");
  timer.mark("download");
  detail::finishDrops(req, ab.data(), hz, limit ? hz + n : nullptr, pts);
  timer.mark("host finish");
  timer.finish();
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
