#pragma once
// Exact drop-cutter on the part's triangles (OpenCAMLib's vocabulary): the lowest tip z at which
// a cutter moving down the tool axis (+z) at (x, y) touches the mesh, from the contacts of its
// profile with each triangle's facet, its edges and its corners.
//
// Which cutters are exact (supports() is true):
// - ball and flat end mills: closed forms (sphere / disc against a plane, a line and a point);
// - every cutter whose profile h(r) (core/cutter.h eq. 4.7) is convex and nondecreasing: bull
//   nose (torus), vee, drill, taper, and the generalized cutter with a torus (R2 > 0) or with its
//   upper cone at least as steep as its bottom cone (β1 + β2 <= 90°). The tip needed to touch a
//   point p is p.z − h(|p.xy − c|), concave over a triangle: a corner is that formula, a facet is
//   touched where h′ equals its slope (a torus of corner radius r at (R − r) + r·sin θ uphill of
//   the axis, θ the facet's angle), an edge where the concave maximisation along it peaks (a
//   cone's root in closed form, the torus' a quartic solved by bracketed Newton steps to float
//   rounding, the kinks between pieces exactly).
// Falls back to the height-map drop (supports() is false, the constructor throws): only the
// generalized cutter without a torus whose upper cone is shallower than its bottom cone
// (R2 = 0, L·tan β2 > 0, β1 + β2 > 90°), a profile with a concave kink.
//
// The height-map drop (gouge_free.h) is exact only at the rays: where the part has a sharp
// feature between two rays (a convex ridge where two patches meet, a silhouette edge), the
// cutter touches the feature itself, which no ray sampled, and the map lifts it short by up to
// the feature's rise above its nearest rays (first order in the spacing). liftOnMesh re-drops the
// CL points near such features on the mesh: after it those points are gouge-free on the mesh to
// float rounding (~1e-9 mm) and touch it where the mesh is what holds them up. Points farther
// from a flagged feature keep the height map's bounds (gouge_free.h (1)-(2): the voxel model's
// error, ≤ voxel/64 quantisation on planes, plus a kink below sharpTol); tests/planner/
// mesh_drop_test.cpp checks both on a ridge and a V groove between rays.
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "core/cutter.h"
#include "core/height_map.h"
#include "core/memory.h"
#include "core/mesh.h"
#include "core/parallel.h"
#include "core/step_laps.h"
#include "planner/mesh_drop_math.h"

namespace voxcam::planner {

namespace detail {
class MeshDropDevice;
}

class MeshDrop {
 public:
  // Buckets the mesh's triangles (those not facing down) in plan view. Throws InputError when
  // the cutter has no closed form here (see supports).
  MeshDrop(const Mesh& mesh, const Cutter& cutter);
  ~MeshDrop();
  MeshDrop(const MeshDrop&) = delete;
  MeshDrop& operator=(const MeshDrop&) = delete;
  // Whether the drop is exact for this cutter (see the top of this file).
  static bool supports(const Cutter& cutter);

  // Lowest gouge-free tip z at (x, y), or `atLeast` when that is higher (-inf when no triangle
  // lies under the cutter): a known lower bound lets most triangles be skipped unvisited.
  double dropZ(double x, double y, double atLeast = -kInf) const;
  // z[k] = dropZ(xy[2k], xy[2k + 1], atLeast ? atLeast[k] : -inf) for k < n, the same bits on
  // every backend. Cpu: OpenMP threads; Cuda: one GPU thread per point, the tables uploaded on
  // the first such call and kept; Auto: Cuda where a device is present, except for a batch
  // below kCudaMinBatch before the tables are on the GPU (the upload would dominate). Throws
  // InputError for a non-finite x, y or NaN bound, ResourceError when CUDA fails (GPU memory),
  // UsageError for a forced Cuda without a device.
  void dropMany(const double* xy, const double* atLeast, size_t n, double* z,
                Backend backend = Backend::Auto) const;
  static constexpr size_t kCudaMinBatch = 4096;
  // below[k] = 1 where dropZ(xy[2k], xy[2k + 1]) < level[k], else 0: a bisection's question,
  // answered for less than the drop costs. Cpu: each search starts 1 µm below the level
  // (triangles that cannot hold the tool there are skipped) and stops at the first that holds it
  // at the level; Cuda: dropMany's kernel with that bound. The same answers on every backend, and
  // as dropZ's. Throws as dropMany (also for a NaN level).
  void belowMany(const double* xy, const double* level, size_t n, uint8_t* below,
                 Backend backend = Backend::Auto) const;
  // Uploads the tables for Cuda drops now where a device is present (a no-op otherwise or when
  // done): a plan calls it on the thread that builds the MeshDrop beside the voxelizer, so the
  // first batch does not wait for the upload. Throws ResourceError when GPU memory is short.
  void prepareDevice() const;
  double radius() const { return radius_; }

 private:
  detail::MeshDropView view() const;
  // Throws InputError for a non-finite x, y or a NaN bound (by the first such index).
  static void checkPoints(const double* xy, const double* atLeast, size_t n);
  // Whether a batch of n runs on the device (dropMany's rule); UsageError for a forced Cuda
  // without a device.
  bool onDevice(size_t n, Backend backend) const;

  detail::MeshDropShape shape_ = detail::MeshDropShape::Ball;
  detail::MeshDropProfile profile_;
  double radius_ = 0;
  Vec2d origin_ = Vec2d::Zero();
  double bucket_ = 1;
  int nbx_ = 0, nby_ = 0;
  std::vector<detail::MeshDropTri, NoInitAllocator<detail::MeshDropTri>> tris_;
  std::vector<int> start_, items_;  // CSR: triangles per bucket, highest first
  std::vector<double> itemTop_;     // per item: its triangle's zmax
  std::vector<double> bucketTop_;   // per bucket: its highest zmax (-inf when empty)
  // meshDropZ's skip test (filled in parallel: not zeroed first).
  std::vector<detail::MeshDropSlab, NoInitAllocator<detail::MeshDropSlab>> triSlab_, bucketSlab_;
  int nBlockX_ = 0;               // blocks of kMeshDropBlock² buckets per row
  std::vector<double> blockTop_;  // per block: its highest zmax (-inf when empty)
  std::vector<detail::MeshDropSlab, NoInitAllocator<detail::MeshDropSlab>> blockSlab_;
  // The tables on the GPU, made by the first Cuda dropMany; the lock also serialises the device
  // calls (their point buffers are reused).
  mutable std::mutex deviceMu_;
  mutable std::unique_ptr<detail::MeshDropDevice> device_;
};

// Cells of a part height map (NaN = air) where a sharp feature may lie between rays: a convex
// kink whose second difference across one cell exceeds the smooth curvature around it by more
// than `tol` (mm), a step steeper than 45°, or the silhouette next to air. A kink below `tol`
// rises at most `tol` above its nearest ray. With `ballRadius` > 0 (a ball end mill of that
// radius, mm) a steep cell is kept only where the map drop's smooth error there, (s²/4)·((1 +
// m²)^{3/2}/R + the surface's convex bend), can exceed `tol`: on a fine map a smooth slope
// steeper than 45° needs no exact drop (at 0.1 mm spacing, R = 3 mm, tol = 5 µm: below ≈ 56°).
std::vector<uint8_t> sharpCells(const HeightMap& top, double tol, double ballRadius = 0);
namespace detail {
// The shape meshDropZ uses for a cutter MeshDrop supports, and its profile (filled for every
// cutter; the Profile shape reads it).
MeshDropShape meshDropShape(const Cutter& cutter);
MeshDropProfile meshDropProfile(const Cutter& cutter);
// sharpCells with every cell on the bounds-checked path: the reference its interior fast path
// is tested against.
std::vector<uint8_t> sharpCellsReference(const HeightMap& top, double tol, double ballRadius = 0);
}  // namespace detail

struct MeshLiftStats {
  size_t checked = 0;   // CL points re-dropped on the mesh
  size_t lifted = 0;    // of those, raised by more than 1e-6 mm
  size_t inserted = 0;  // points added where a chord cut the mesh
  double maxLift = 0;   // mm
  int dropCalls = 0;    // batches handed to MeshDrop::dropMany (the re-drop, then one per depth)
  double dropS = 0;     // wall time inside those calls (the rest is the host's own work)
  StepTimes steps;      // wall time of each step, in order (StepLaps)
};

// Raises each point whose cutter footprint (radius + one cell) covers a cell of `sharp` (a mask
// over `layout`'s cells) to the mesh drop when that is higher; points are not lowered and not
// moved in xy (a lower bound such as the floor stays kept). `layout` is the ray grid the passes
// were dropped on. Then, next to such points, halves each chord whose midpoint is more than
// `chordTol` below the mesh drop there (up to 4 times): rolling over a ridge the CL path bends
// with the cutter's radius, and a chord between two gouge-free points sags into the ridge by
// δ²(1 + slope²)^{3/2}/(8R) (13 µm for δ = 0.2 mm, slope 1, R = 1.5 mm).
// The drops run as batches on `backend` (MeshDrop::dropMany): every checked point of every pass
// in one, then one per halving round; the result is the same on every backend. Throws
// InputError when `sharp` does not cover `layout`.
MeshLiftStats liftOnMesh(const MeshDrop& drop, const HeightMap& layout,
                         const std::vector<uint8_t>& sharp, std::vector<std::vector<Vec3d>>& passes,
                         double chordTol = 0.001, Backend backend = Backend::Auto);

}  // namespace voxcam::planner
