#pragma once
// SdfGrid: the voxel model of part and stock (Tarbutton et al. 2013's byte voxels).
//
// Value per voxel: 255 inside, 0 outside, 128 on the surface, with a linear ramp of
// `rampVoxels` voxels across it — a clamped, quantised signed distance:
//     byte = clamp(round(128 - 128 * d / w), 0, 255),   w = rampVoxels * voxel / 2,
// d the signed distance in mm (< 0 inside). One byte step is w/128 mm (1/64 voxel at the
// default ramp of 4). Sampling is trilinear; the surface is the 128 iso-level.
//
// Storage is sparse bricks of kBrick³ voxels: a brick is uniform-outside, uniform-inside (its tag
// alone) or allocated in a pool, so memory follows surface area, not volume. The layout
// (SdfGridView, sdf_grid_view.h) is the same on CPU and GPU.
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "core/math.h"
#include "core/memory.h"
#include "core/sdf_grid_view.h"

namespace voxcam {

// The pool of allocated bricks: its bytes are written by whoever fills it (a 40 MB pool from the
// GPU voxelizer is copied in on all threads, not zero-filled first on one); NoInitAllocator.
using BrickPool = std::vector<uint8_t, NoInitAllocator<uint8_t>>;

// A grid's table and pool bytes in GPU memory, in the host's layout (SdfGrid::deviceCopy). Made
// by the CUDA voxelizer from its own result buffers, which it would otherwise free; the
// shared_ptr's deleter frees them. Device pointers: dereferenced only in device code.
struct SdfGridDeviceCopy {
  const uint32_t* table = nullptr;
  const uint8_t* pool = nullptr;
  size_t tableEntries = 0, poolBytes = 0;
};

struct GridSpec {
  Vec3d origin = Vec3d::Zero();  // world position of voxel (0,0,0)'s centre, mm
  double voxel = 1.0;            // voxel edge, mm
  Vec3i dims = Vec3i::Zero();    // voxels per axis
  double rampVoxels = 4.0;       // width of the 0..255 ramp across the surface, in voxels

  // Smallest grid covering `box` plus `margin` mm on every side at voxel size v.
  static GridSpec covering(const Aabb& box, double v, double margin, double rampVoxels = 4.0);
  Vec3d worldOf(const Vec3d& ijk) const { return origin + voxel * ijk; }
  Vec3d gridOf(const Vec3d& p) const { return (p - origin) / voxel; }
  Aabb bounds() const;  // box spanned by voxel centres
  double rampHalfWidth() const { return 0.5 * rampVoxels * voxel; }
};

class SdfGrid {
 public:
  static constexpr int kBrick = kSdfBrick;
  static constexpr uint32_t kOutside = kSdfBrickOutside;
  static constexpr uint32_t kInside = kSdfBrickInside;

  SdfGrid() = default;
  // All bricks uniform: `inside` true fills with 255, else 0. Throws on invalid specs and
  // checks the brick table against the memory budget.
  explicit SdfGrid(const GridSpec& spec, bool inside = false);

  // Builds from an analytic signed distance (mm, < 0 inside), evaluating only bricks near the
  // surface (a brick whose centre is farther than its half-diagonal + ramp is uniform). Lipschitz-1
  // SDFs are required for that shortcut. Checks the estimate against the memory budget first.
  // `sdf` is called from several threads at once; NaN reads as outside. Bricks that come out
  // uniform are not allocated, and the build is deterministic (same bytes for any thread count).
  // Throws InputError (invalid spec) or ResourceError (over the budget, naming the bytes needed).
  static SdfGrid fromSdf(const GridSpec& spec, const std::function<double(const Vec3d&)>& sdf);
  // Adopts a finished table/pool layout as is (the voxelizer builds it directly). Validates the
  // spec, the table size and every pool index; checks the memory budget. Throws InputError on a
  // mismatch, ResourceError over the budget.
  static SdfGrid fromLayout(const GridSpec& spec, std::vector<uint32_t> table, BrickPool pool);

  // A grid whose bytes are in GPU memory only: the CUDA voxelizer's result when its caller asked
  // for no host copy (VoxelizeOptions::hostCopy), which a ray cast on the device reads where it
  // is, so the host never pays the download (a fresh pinned staging buffer cost 26 ms of the
  // whole plan). Reading its bytes on the host (view(), get(), sample(), distance(), gradient(),
  // raycast(), table(), pool()) or editing them (set(), compact()) throws InternalError. Throws
  // InternalError when `copy` is null or does not match the spec's layout.
  static SdfGrid onDeviceOnly(const GridSpec& spec, std::shared_ptr<const SdfGridDeviceCopy> copy);
  // False for a grid made by onDeviceOnly (and its copies).
  bool hasHostBytes() const { return !deviceOnly_; }

  const GridSpec& spec() const { return spec_; }
  Vec3i brickDims() const { return brickDims_; }

  uint8_t get(int i, int j, int k) const;  // outside the grid: 0
  // Allocates the brick (filled with its uniform value) when needed, so it is not thread-safe;
  // voxels outside the grid are ignored.
  void set(int i, int j, int k, uint8_t v);
  static uint8_t encode(double d, double w);
  static double decode(uint8_t v, double w);

  float sample(const Vec3d& p) const;     // trilinear byte value at world p (mm)
  double distance(const Vec3d& p) const;  // signed mm from the trilinear value, clamped to ±w
  Vec3d gradient(const Vec3d& p) const;   // of the byte field, central differences
  bool inside(const Vec3d& p) const { return sample(p) > 128.0f; }
  // Marches o + t·dir (dir unit) from t = 0 to tMax in steps ≤ half a voxel, and bisects the first
  // crossing of the 128 level to within tol mm. Returns t or nullopt.
  std::optional<double> raycast(const Vec3d& o, const Vec3d& dir, double tMax,
                                double tol = 1e-4) const;

  // Replaces allocated bricks that became uniform by their tag (after material removal).
  size_t compact();

  size_t allocatedBricks() const;
  size_t memoryBytes() const;  // host bytes: table + pool (0 for a device-only grid)
  // Bytes a grid of `spec` needs for a surface of `surfaceAreaMm2` (bricks the surface crosses).
  static size_t estimateBytes(const GridSpec& spec, double surfaceAreaMm2);

  SdfGridView view() const;  // non-owning, for HD code and device upload
  // The view of any storage in this layout (the simulator's stock keeps its own pool).
  static SdfGridView makeView(const GridSpec& spec, const Vec3i& brickDims, const uint32_t* table,
                              const uint8_t* pool);

  // Raw layout, for serialisation and device upload.
  const std::vector<uint32_t>& table() const {
    requireHostBytes();
    return table_;
  }
  const BrickPool& pool() const {
    requireHostBytes();
    return pool_;
  }

  // The same bytes in GPU memory where whoever built the grid left them there (the CUDA
  // voxelizer), so a ray cast on the device uploads nothing; null otherwise. Copies of the grid
  // share it; set() and compact() drop it, so it never describes other bytes than the host's.
  const std::shared_ptr<const SdfGridDeviceCopy>& deviceCopy() const { return device_; }
  // Attaches a device copy; throws InternalError when its sizes do not match the host layout.
  void attachDeviceCopy(std::shared_ptr<const SdfGridDeviceCopy> copy);
  // The layout's view on the device copy's bytes (for device code only); throws InternalError
  // when the grid has no device copy.
  SdfGridView deviceView() const;

 private:
  static constexpr int kBrickVoxels = kBrick * kBrick * kBrick;
  GridSpec spec_;
  Vec3i brickDims_ = Vec3i::Zero();
  std::vector<uint32_t> table_;  // kOutside | kInside | pool index + 2
  BrickPool pool_;               // allocated bricks, kBrickVoxels each, x fastest
  std::shared_ptr<const SdfGridDeviceCopy> device_;  // see deviceCopy()
  bool deviceOnly_ = false;                          // see onDeviceOnly()

  void requireHostBytes() const {
    if (deviceOnly_) throwDeviceOnly();
  }
  [[noreturn]] static void throwDeviceOnly();
};

}  // namespace voxcam
