#pragma once
// A voxel model kept on the GPU for repeated height-map ray casts (the paper's setting: the model
// lives in device memory, so a cast costs the kernel and the height-map download only).
// castHeightMapCuda uploads a DeviceSdfGrid per call; callers that cast the same grid several
// times (or benchmarks of the cast itself) keep one. The bytes are a snapshot: later changes to
// the SdfGrid are not seen.
#include <memory>

#include "core/sdf_grid.h"
#include "planner/machining_plane.h"

namespace voxcam::planner {

class DeviceSdfGrid {
 public:
  // Uploads table and pool and builds the column skip table on the device. Throws
  // NotImplementedError without CUDA, ResourceError when the GPU memory is short.
  explicit DeviceSdfGrid(const SdfGrid& grid);
  ~DeviceSdfGrid();
  DeviceSdfGrid(const DeviceSdfGrid&) = delete;
  DeviceSdfGrid& operator=(const DeviceSdfGrid&) = delete;

  // Same result as castHeightMap(grid, plane, layout, opts) on the CPU (detail::castDown).
  HeightMap cast(const MachiningPlane& plane, const HeightMap& layout,
                 const RaycastOptions& opts = {}) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace voxcam::planner
