#pragma once
// Stock: the workpiece being cut, as a sparse-brick byte grid in exactly SdfGrid's layout
// (core/sdf_grid.h, core/sdf_grid_view.h: 255 inside, 0 outside, 128 on the surface, linear ramp
// of rampVoxels), plus attribution: a uint32 per voxel of every allocated brick (a second pool
// aligned with the byte pool) holding the index of the move that last lowered that voxel.
//
// The simulator owns its storage (rather than an SdfGrid) because removal writes bricks in
// parallel, recycles freed pool slots without renumbering (so the attribution pool stays aligned)
// and mirrors table and pools on the GPU; view() gives the read-only SdfGridView that SdfGrid
// code (sampling, marching cubes) uses.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/math.h"
#include "core/sdf_grid_view.h"
#include "simulator/removal_impl.h"

namespace voxcam {
struct Mesh;
}

namespace voxcam::simulator {

constexpr uint32_t kNoMove = detail::kNoMove;

// The grid geometry (same meaning as core::GridSpec).
struct StockSpec {
  Vec3d origin = Vec3d::Zero();  // world position of voxel (0,0,0)'s centre, mm
  double voxel = 1.0;            // mm
  Vec3i dims = Vec3i::Zero();    // voxels per axis
  double rampVoxels = 4.0;
  double rampHalfWidth() const { return 0.5 * rampVoxels * voxel; }
  Vec3i brickDims() const;
  // Smallest grid covering `box` with `margin` mm on every side at voxel size v.
  static StockSpec covering(const Aabb& box, double v, double margin, double rampVoxels = 4.0);
};

class Stock {
 public:
  static constexpr int kBrick = detail::kB;

  Stock() = default;
  // All bricks uniform (inside or outside).
  explicit Stock(const StockSpec& spec, bool inside = false);

  // Builders. `margin` < 0 picks ramp + 2 voxels. Each estimates its memory first and throws
  // ResourceError naming what it needs and the finest voxel that fits (checkMemory).
  static Stock box(const Aabb& box, double voxel, double margin = -1);
  // Cylinder about X from x0 to x1 with `radius` (the A axis).
  static Stock cylinderX(double x0, double x1, double radius, double voxel, double margin = -1);
  // From an analytic signed distance (mm, < 0 inside, 1-Lipschitz) over `bounds`; only bricks
  // near the surface are evaluated. `surfaceArea` (mm²) feeds the memory estimate.
  static Stock fromSdf(const Aabb& bounds, double voxel, double surfaceArea,
                       const std::function<double(const Vec3d&)>& sdf, double margin = -1);
  // Mesh blank (closed, outward), signed distance through the CGAL MeshQuery.
  static Stock fromMesh(const Mesh& mesh, double voxel, double margin = -1);
  // BLANK strings of INTERFACES.md: "box:x0,y0,z0,x1,y1,z1" | "cyl:x0,x1,radius" | a mesh path.
  // Throws InputError naming the spec.
  static Stock fromBlank(const std::string& blank, double voxel);

  // Bytes a stock of `spec` needs for a surface of `areaMm2` (table, byte pool, attribution),
  // with room for the surface the cut adds.
  static size_t estimateBytes(const StockSpec& spec, double areaMm2);
  // Throws ResourceError when estimateBytes exceeds the memory budget; the message names the
  // need and the finest voxel that fits.
  static void checkBudget(const Aabb& box, double voxel, double margin, double areaMm2,
                          const std::string& what);

  const StockSpec& spec() const { return spec_; }
  Vec3i brickDims() const { return bdims_; }
  int brickIndex(int bi, int bj, int bk) const { return bi + bdims_.x() * (bj + bdims_.y() * bk); }

  uint8_t get(int i, int j, int k) const;       // outside the grid: 0
  uint32_t moveAt(int i, int j, int k) const;   // kNoMove when never cut (or uniform brick)
  void set(int i, int j, int k, uint8_t v);     // allocates when needed (tests, builders)
  float sample(const Vec3d& p) const;           // trilinear byte at world p (mm)
  double distance(const Vec3d& p) const;        // signed mm from the trilinear byte, clamped to ±w
  bool inside(const Vec3d& p) const { return sample(p) > 128.0f; }
  // First crossing of the 128 level along o + t·dir (dir unit), t in [0, tMax], bisected to tol.
  std::optional<double> raycast(const Vec3d& o, const Vec3d& dir, double tMax,
                                double tol = 1e-4) const;

  // Volume inside (mm³): each voxel contributes clamp(0.5 + (byte-128)·w/(128·voxel), 0, 1)·voxel³
  // (the slab fraction of its signed distance), uniform-inside bricks their whole volume.
  double insideVolume() const;

  // Distinct move indices that last cut voxels within `radius` mm of p (ascending).
  std::vector<uint32_t> movesNear(const Vec3d& p, double radius) const;

  // Frees allocated bricks that became uniform (all 0 -> outside; all 255 and never cut -> inside).
  size_t compact();

  size_t allocatedBricks() const { return allocated_; }
  size_t memoryBytes() const;
  Aabb materialBounds() const { return materialBounds_; }  // box of the initial material (mm)
  // Largest distance of any material from the X axis (mm): the blank's radius for cylinders,
  // else from the corners of materialBounds().
  double materialRadius() const;
  // The same about X (axis 0) or Y (axis 1: from the corners of materialBounds() in x, z).
  double materialRadius(uint32_t axis) const;
  void setMaterialRadius(double r) { materialRadius_ = r; }

  SdfGridView view() const;
  detail::StockView mutableView();

  // Raw layout (serialisation, device mirror). Pool slots listed in freeSlots() are unused.
  const std::vector<uint32_t>& table() const { return table_; }
  const std::vector<uint8_t>& pool() const { return pool_; }
  const std::vector<uint32_t>& movePool() const { return moves_; }
  std::vector<uint32_t>& tableMut() { return table_; }
  std::vector<uint8_t>& poolMut() { return pool_; }
  std::vector<uint32_t>& movePoolMut() { return moves_; }
  const std::vector<uint32_t>& freeSlots() const { return free_; }
  // Allocates a pool slot for brick b filled with `fill` and no attribution; returns the slot.
  uint32_t allocateBrick(int b, uint8_t fill);
  void freeBrick(int b, uint32_t tag);  // b must be allocated; tag kTagOutside/kTagInside
  // Reserves pool capacity for `bricks` allocated bricks (address space only until used), so
  // bricks allocated while cutting do not move the pools.
  void reservePool(size_t bricks);
  // Rebuilds the allocation count and free list from the table (after loading raw data).
  void rebuildFreeList();
  void setMaterialBounds(const Aabb& b) { materialBounds_ = b; }

 private:
  StockSpec spec_;
  Vec3i bdims_ = Vec3i::Zero();
  std::vector<uint32_t> table_;
  std::vector<uint8_t> pool_;
  std::vector<uint32_t> moves_;
  std::vector<uint32_t> free_;
  size_t allocated_ = 0;
  Aabb materialBounds_;
  double materialRadius_ = -1;
};

}  // namespace voxcam::simulator
