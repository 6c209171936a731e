#pragma once
// A MeshDrop's tables kept on the GPU for batched exact drops (mesh_drop_cuda.cu; no CUDA header
// here, so a CPU-only build and the host sources include it). Internal to mesh_drop.cpp.
#include <cstddef>
#include <memory>

#include "planner/mesh_drop_math.h"

namespace voxcam::planner::detail {

class MeshDropDevice {
 public:
  // Uploads the tables `host` points to (host memory). Throws std::runtime_error on a CUDA error
  // (MeshDrop turns it into a ResourceError), NotImplementedError in a build without CUDA.
  explicit MeshDropDevice(const MeshDropView& host);
  ~MeshDropDevice();
  MeshDropDevice(const MeshDropDevice&) = delete;
  MeshDropDevice& operator=(const MeshDropDevice&) = delete;

  // z[k] = meshDropZ(tables, xy[2k], xy[2k + 1], atLeast ? atLeast[k] : -inf), one thread per
  // point. One call at a time (the caller holds MeshDrop's lock: the buffers are reused).
  void drop(const double* xy, const double* atLeast, size_t n, double* z);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace voxcam::planner::detail
