#pragma once
// Host loops of the CUDA gouge-free update, in a C++ source so they run on OpenMP threads (.cu host
// code is compiled without OpenMP). Internal to gouge_free_cuda.cu.
#include <cstdint>
#include <vector>

#include "core/memory.h"
#include "planner/gouge_free.h"

namespace voxcam::planner::detail {

// Lattice indices sent to the device are 32-bit, clamped to ±kLatticeClamp: a clamped point is
// still far outside any map's margin (gouge_free_cuda.cu checks the map against the clamp), so it
// reads no material exactly as the unclamped one does.
constexpr long long kLatticeClamp = 1LL << 30;

// ab as latticeIndices (2 per point) and ab32, the same clamped, in one parallel pass. ab is
// unconstructed storage (NoInitAllocator) written here: a vector's serial zero fill of 16 MB for
// a million points cost more than the device's drops.
using LatticeBuffer = std::vector<long long, NoInitAllocator<long long>>;
void latticeIndicesPacked(const DropMap& m, const std::vector<Vec3d>& pts, LatticeBuffer& ab,
                          int32_t* ab32);

}  // namespace voxcam::planner::detail
