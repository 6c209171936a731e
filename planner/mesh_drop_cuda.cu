// CUDA twin of MeshDrop::dropZ (mesh_drop.cpp): one thread per point, the same detail::meshDropZ
// (mesh_drop_math.h) on the same tables, so the two backends give the same bits. This file is
// compiled with --fmad=false (planner/CMakeLists.txt): nvcc would otherwise contract a·b + c
// into FMAs the host (built with -ffp-contract=off) does not form, and the drops would differ in
// the last bits. The tables are uploaded once per MeshDrop; point and result buffers are reused
// across calls (liftOnMesh's rounds).
#include <cuda_runtime.h>

#include <string>

#include "core/cuda_buffer.cuh"
#include "planner/mesh_drop_device.h"

namespace voxcam::planner::detail {

namespace {

// The failing step named for MeshDrop's error (a voxcam error, rethrown as it is).
void check(cudaError_t e, const char* what) {
  cuda::check(e, (std::string("exact mesh drop on CUDA: ") + what).c_str());
}

template <typename T>
using Buffer = cuda::GrowBuffer<T>;

// One kernel per shape (meshDropZFor), so the ball's keeps its registers.
template <MeshDropShape S>
__global__ void dropKernel(MeshDropView v, const double2* __restrict__ xy,
                           const double* __restrict__ atLeast, long long n,
                           double* __restrict__ z) {
  const long long k = blockIdx.x * (long long)blockDim.x + threadIdx.x;
  if (k >= n) return;
  const double2 p = xy[k];
  z[k] = meshDropZFor<S>(v, p.x, p.y, atLeast ? atLeast[k] : -dropInf());
}

}  // namespace

struct MeshDropDevice::Impl {
  Buffer<MeshDropTri> tris;
  Buffer<int> start, items;
  Buffer<double> itemTop, bucketTop;
  Buffer<MeshDropSlab> triSlab, bucketSlab, blockSlab;
  Buffer<double> blockTop;
  Buffer<double2> xy;
  Buffer<double> atLeast, z;
  MeshDropView view;
};

MeshDropDevice::MeshDropDevice(const MeshDropView& host) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  const size_t buckets = size_t(host.nbx) * size_t(host.nby);
  m.view = host;
  m.view.tris = m.tris.upload(host.tris, host.nTris);
  m.view.start = m.start.upload(host.start, buckets + 1);
  m.view.items = m.items.upload(host.items, host.nItems);
  m.view.itemTop = m.itemTop.upload(host.itemTop, host.nItems);
  m.view.bucketTop = m.bucketTop.upload(host.bucketTop, buckets);
  m.view.triSlab = m.triSlab.upload(host.triSlab, host.nTris);
  m.view.bucketSlab = m.bucketSlab.upload(host.bucketSlab, buckets);
  const size_t blocks =
      size_t(host.nBlockX) * size_t((host.nby + kMeshDropBlock - 1) / kMeshDropBlock);
  m.view.blockTop = m.blockTop.upload(host.blockTop, blocks);
  m.view.blockSlab = m.blockSlab.upload(host.blockSlab, blocks);
}

MeshDropDevice::~MeshDropDevice() = default;

void MeshDropDevice::drop(const double* xy, const double* atLeast, size_t n, double* z) {
  if (n == 0) return;
  Impl& m = *impl_;
  double2* dxy = m.xy.reserve(n);
  check(cudaMemcpy(dxy, xy, n * sizeof(double2), cudaMemcpyHostToDevice), "upload points");
  double* dlo = nullptr;
  if (atLeast) {
    dlo = m.atLeast.reserve(n);
    check(cudaMemcpy(dlo, atLeast, n * sizeof(double), cudaMemcpyHostToDevice), "upload bounds");
  }
  double* dz = m.z.reserve(n);
  constexpr int kThreads = 128;
  const unsigned blocks = unsigned((n + kThreads - 1) / kThreads);
  if (m.view.shape == MeshDropShape::Ball)
    dropKernel<MeshDropShape::Ball><<<blocks, kThreads>>>(m.view, dxy, dlo, (long long)n, dz);
  else if (m.view.shape == MeshDropShape::Flat)
    dropKernel<MeshDropShape::Flat><<<blocks, kThreads>>>(m.view, dxy, dlo, (long long)n, dz);
  else
    dropKernel<MeshDropShape::Profile><<<blocks, kThreads>>>(m.view, dxy, dlo, (long long)n, dz);
  check(cudaGetLastError(), "kernel launch");
  check(cudaMemcpy(z, dz, n * sizeof(double), cudaMemcpyDeviceToHost), "kernel");
}

}  // namespace voxcam::planner::detail
