#pragma once
// Host loops of the CUDA gouge-free update, in a C++ source so they run on OpenMP threads (.cu host
// code is compiled without OpenMP). Internal to gouge_free_cuda.cu.
#include <cstdint>
#include <vector>

#include "planner/gouge_free.h"

namespace voxcam::planner::detail {

// Lattice indices sent to the device are 32-bit, clamped to ±kLatticeClamp: a clamped point is
// still far outside any map's margin (gouge_free_cuda.cu checks the map against the clamp), so it
// reads no material exactly as the unclamped one does.
constexpr long long kLatticeClamp = 1LL << 30;

// ab as latticeIndices (2 per point) and ab32, the same clamped, in one parallel pass.
void latticeIndicesPacked(const DropMap& m, const std::vector<Vec3d>& pts,
                          std::vector<long long>& ab, int32_t* ab32);

}  // namespace voxcam::planner::detail
