#pragma once
// Stock files and surface export.
//
// `.vxs` (voxcam stock), little-endian:
//   "VXCSTK01" | u32 version (1) | u32 flags (bit 0: pools run-length coded, bit 1: attribution)
//   | f64 origin[3], voxel, rampVoxels | i32 dims[3] | f64 materialBounds min[3], max[3]
//   | f64 materialRadius | u64 tableCount | u64 brickCount
//   | u32 table[tableCount]   (0 outside, 1 inside, 2 + k = k-th stored brick)
//   | bytes: brickCount·512 voxels, raw or RLE (u8 run length 1..255, u8 value)*
//   | attribution: brickCount·512 u32, raw or RLE (u32 run length, u32 value)*
// Bricks are renumbered densely in table order on save (free pool slots are dropped).
// Files are written under a temporary name and renamed on success.
#include <string>

#include "simulator/stock.h"

namespace voxcam::simulator {

// Throws ResourceError/InputError when the file cannot be written.
void saveStock(const Stock& stock, const std::string& path, bool compress = true);
// Throws InputError (path) for a missing, truncated or malformed file.
Stock loadStock(const std::string& path);

// Marching-cubes surface (core/marching_cubes.h) as binary STL / binary little-endian PLY,
// through a temporary name. Returns the triangle count.
size_t exportStl(const Stock& stock, const std::string& path);
size_t exportPly(const Stock& stock, const std::string& path);

}  // namespace voxcam::simulator
