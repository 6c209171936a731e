#pragma once
// Mesh → SdfGrid voxelization (Tarbutton et al. 2013, section 3), CPU (OpenMP) and CUDA.
//
// Two methods share one brick pipeline: triangles are binned per brick column; each voxel column
// gets its crossings with the surface (column parity along +z; ties broken by a fixed symbolic
// perturbation of the column, so a column through a shared edge or vertex is counted once); a brick
// within the ramp of a triangle's box is computed voxel by voxel, every other brick is uniform by
// the parity of one of its voxels.
//   NarrowBand (default): byte = encode(±exact point-triangle distance), exact within the ramp.
//   Supersample (the paper's): 8³ inside/outside sub-samples per voxel averaged into an inside
//     fraction f; stored as encode((0.5 − f)·voxel), the distance f implies for a locally planar
//     surface, so both methods keep the SdfGrid meaning and the paper's 128 level (f = 1/2).
#include <cstdint>
#include <vector>

#include "core/mesh.h"
#include "core/parallel.h"
#include "core/sdf_grid.h"

namespace voxcam {

enum class VoxelizeMethod { NarrowBand, Supersample };

struct VoxelizeOptions {
  double voxel = 0.5;       // mm
  double margin = -1;       // mm of empty space around the mesh box; < 0: ramp + 2 voxels
  double rampVoxels = 4.0;  // SdfGrid ramp
  VoxelizeMethod method = VoxelizeMethod::NarrowBand;
  int supersample = 8;             // sub-samples per axis for Supersample
  Backend backend = Backend::Cpu;  // Auto resolves through resolveBackend
  bool checkClosed = true;         // refuse meshes with boundary or non-manifold edges
  // CUDA only (ignored on the CPU): false leaves the grid's bytes in GPU memory and returns
  // SdfGrid::onDeviceOnly, for a caller that only casts it there (the planner); the download
  // and its pinned staging are skipped.
  bool hostCopy = true;
  // CUDA variants the benchmarks and the GPU tests compare (the bricks are the same):
  int cudaMinBlocks = 2;       // the narrow-band kernel's blocks per SM, 1 or 2 (voxelize_cuda.cu)
  bool cudaHostSetup = false;  // triangle setup and binning on the host (prepare) instead
};

// Voxelizes a closed mesh on the grid covering its box (+margin). Throws InputError when the mesh
// is empty or not closed, ResourceError when the grid would exceed the memory budget.
SdfGrid voxelize(const Mesh& mesh, const VoxelizeOptions& opts = {});
// The same on a given grid (e.g. the part's grid for a mesh blank).
SdfGrid voxelize(const Mesh& mesh, const GridSpec& spec, const VoxelizeOptions& opts);

// Edges used by exactly one triangle / by more than two (ignoring orientation).
struct EdgeCounts {
  size_t boundary = 0;
  size_t nonManifold = 0;
};
EdgeCounts countOpenEdges(const Mesh& mesh);

// The brick layout the voxelizer produces (SdfGrid's table/pool format), before it becomes an
// SdfGrid. Exposed so the CPU and CUDA paths can be compared byte for byte.
struct VoxelBricks {
  std::vector<uint32_t> table;  // kSdfBrickOutside | kSdfBrickInside | pool index + 2
  BrickPool pool;               // 512 bytes per allocated brick, x fastest
};
VoxelBricks voxelizeBricksCpu(const Mesh& mesh, const GridSpec& spec, const VoxelizeOptions& opts);
// CUDA twin (voxelize_cuda.cu); throws NotImplementedError when CUDA was not built.
VoxelBricks voxelizeBricksCuda(const Mesh& mesh, const GridSpec& spec, const VoxelizeOptions& opts);
// Wraps a brick layout into an SdfGrid.
SdfGrid sdfGridFromBricks(const GridSpec& spec, const VoxelBricks& bricks);

}  // namespace voxcam
