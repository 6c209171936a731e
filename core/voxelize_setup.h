#pragma once
// Host-side preparation shared by the CPU and CUDA voxelizers (internal to core/voxelize*): the
// triangles as plain doubles, their CSR binning per brick column and the allocated-brick marks.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <vector>

#include "core/memory.h"
#include "core/voxelize.h"
#include "core/voxelize_impl.h"

namespace voxcam {
struct Mesh;
struct GridSpec;
struct VoxelizeOptions;
}  // namespace voxcam

namespace voxcam::vox {

struct Setup {
  std::vector<Tri, NoInitAllocator<Tri>> tris;  // every one written by prepare's parallel pass
  int nx = 0, ny = 0, nz = 0, bx = 0, by = 0, bz = 0;
  double ox = 0, oy = 0, oz = 0, voxel = 1;
  double w = 1;     // ramp half-width, mm
  double band = 1;  // triangles farther than this from a voxel do not change its byte, mm
  int sub = 1;      // sub-samples per axis (1: narrow band)
  std::vector<uint32_t> colStart;   // bx·by + 1 offsets into colTris
  std::vector<uint32_t> colTris;    // triangle indices per brick column (xy box grown by band)
  std::vector<uint8_t> alloc;       // per brick: 1 when computed voxel by voxel
  std::vector<uint32_t> poolIndex;  // per brick: rank among allocated bricks
  size_t allocated = 0;
  int minBlocks = 2;  // VoxelizeOptions::cudaMinBlocks
};

// Voxel index range [lo, hi] of centres inside [a, b] along one axis (hi < lo when none).
inline void voxelRange(double a, double b, double o, double v, int n, int& lo, int& hi) {
  const double fa = std::ceil((a - o) / v), fb = std::floor((b - o) / v);
  lo = fa < 0 ? 0 : (fa > n ? n : int(fa));
  hi = fb < -1 ? -1 : (fb > n - 1 ? n - 1 : int(fb));
}

// Sub-sample offset s of `sub` inside a voxel, in voxels from its centre.
inline double subOffset(int s, int sub) { return (s + 0.5) / sub - 0.5; }

// CUDA twin of the CPU brick loop (voxelize_cuda.cu): fills table and pool (pool sized
// allocated · 512). Throws ResourceError/InternalError on device failures.
void voxelizeBricksDevice(const Setup& s, std::vector<uint32_t>& table, BrickPool& pool);

// The same with the setup on the device too (voxelize_cuda.cu): the triangles, their brick-column
// bins, the allocation marks and pool ranks are built there from the mesh's vertex and index
// arrays (prepare() without the host loops and the 72-byte-per-triangle upload). Column lists are
// in atomic order, which changes a byte at most at a rounding tie (the distance culls are exact
// bounds up to rounding). Throws InputError for a triangle index outside the vertex array,
// ResourceError/InternalError on device failures.
void voxelizeBricksDeviceMesh(const Mesh& mesh, const GridSpec& spec, const VoxelizeOptions& opts,
                              std::vector<uint32_t>& table, BrickPool& pool);

// voxelize()'s CUDA path: voxelizeBricksDeviceMesh, then on the device what adoptBricks
// (voxelize.cpp) does on the host — far-face voxels outside the grid zeroed, allocated bricks that
// came out uniform turned into tags, the pool compacted in brick order — so only the kept bricks
// come back: the layout SdfGrid::fromLayout adopts as is (the same bytes as adoptBricks of
// voxelizeBricksDeviceMesh's output). With `edges`, the closed-mesh check of validate() runs on
// the device as well (edge keys radix-sorted, runs counted): the same counts as countOpenEdges,
// checked before any brick is computed. With `device`, the result's device buffers are kept there
// (SdfGrid::deviceCopy) instead of freed.
void voxelizeGridDevice(const Mesh& mesh, const GridSpec& spec, const VoxelizeOptions& opts,
                        std::vector<uint32_t>& table, BrickPool& pool, EdgeCounts* edges,
                        std::shared_ptr<const SdfGridDeviceCopy>* device = nullptr);

}  // namespace voxcam::vox
