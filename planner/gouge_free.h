#pragma once
// Gouge-free CL heights from a part HeightMap and a generalized cutter (Tarbutton et al. 2013,
// section 4.3, steps 1–8): for a CL point, every height-map cell under the cutter gives the tip
// height at which the cutter just touches it, part_top(cell) − heightAt(r); the CL point takes the
// largest (the tool is lifted until nothing is gouged), optionally no deeper than a depth of cut
// below the blank.
//
// CL points live on a lattice of spacing/sub (sub points per height-map cell per axis, "a fraction
// of the voxel"); a point is snapped to it, so the stencil of exact cell distances is precomputed
// per sub-cell offset and the max runs over contiguous rows (SIMD on the CPU, one thread per point
// on the GPU).
//
// GUARANTEE. Let ε_ray be the height-map error against the model (the ray cast is exact on the
// trilinear field, so ε_ray is float rounding, ~1e-5 mm) and ε_model the model's error against the
// true part (SdfGrid: ≤ voxel/64 quantisation + the trilinear error ~voxel²·κ/8 on curved
// surfaces, κ the curvature). A CL point from dropZ
//   (1) puts no height-map sample inside the cutter by more than 1e-5 mm (float rounding; stencil
//       heights are rounded down), hence the cutter is clear of the part's own model at every ray
//       by ε_ray, and of the true part there by ε_model;
//   (2) between rays, by at most the rise of surface and cutter across the distance to the nearest
//       ray (≤ s/√2, s the height-map spacing): second order (≈ s²/(4ρ), ρ the smaller curvature
//       radius of surface and cutter) where a smooth profile (ball, bull) touches a smooth
//       surface; first order but ≤ s/√2 at a sharp cutter feature (a flat end's corner, a vee's
//       tip) — measured ≤ 0.03 mm (ball, bull) and ≤ 0.125 mm (flat, vee) at s = 0.25 mm;
//   (3) on a vertical wall or a sharp edge between rays, the cutter's side may enter the wall
//       horizontally by less than one spacing s — unless the map went through guardSteepJumps
//       (plan_job does): then it stays out of every cell next to a jump, and may enter a wall only
//       where its footprint circle cuts a cell edge between two guarded samples, by the sagitta
//       ≤ s²/(8R) (R the cutter radius; 2.6 µm for s = 0.25 mm, R = 3 mm).
// Tests check (1)–(3) against analytic surfaces and against the CGAL distance to the mesh.
#include <vector>

#include "core/cutter.h"
#include "core/height_map.h"
#include "core/parallel.h"
#include "planner/gouge_free_impl.h"

namespace voxcam::planner {

struct GougeFreeOptions {
  int sub = 4;                  // lattice points per height-map cell per axis
  double allowance = 0;         // mm of stock to leave: the cutter is grown by it in every direction
  Backend backend = Backend::Cpu;
};

// A cutter stencil on a height-map grid: per sub-cell offset, rows of cells with heights.
struct DropKernel {
  int sub = 1;
  double spacing = 1, radius = 0;  // radius: cells with centre within it are under the cutter
  int reach = 0;                   // cells from the CL cell to the farthest stencil cell
  std::vector<int> setStart;
  std::vector<detail::KernelRow> rows;
  std::vector<float> h;
};

// A wall-safe copy of a part height map: a sample whose 8-neighbour is higher by more than
// `minJump` (a wall or an edge steeper than atan(minJump/s)), or that is NaN (air) next to
// material, takes that neighbour's height. A wall lies somewhere between two samples; raising the
// low one keeps the cutter out of the whole cell in between, so it cannot reach into the wall (it
// leaves at most one spacing of stock beside it instead). Slopes below the threshold are left to
// guarantee (2).
HeightMap guardSteepJumps(const HeightMap& map, double minJump);
namespace detail {
// guardSteepJumps with every cell bounds-checked: the reference of its interior path.
HeightMap guardSteepJumpsReference(const HeightMap& map, double minJump);
}  // namespace detail

// Builds the stencil of `cutter` grown by `allowance` (the Minkowski sum with a ball: h_A(r) =
// min over the profile of h(ρ) − √(A² − (r − ρ)²), so h_A(0) = −A). Throws InputError for sub < 1.
DropKernel makeDropKernel(const Cutter& cutter, double spacing, int sub, double allowance = 0);

// A height map padded for a stencil, with lattice helpers. NaN cells hold kNoMaterial.
class DropMap {
 public:
  DropMap() = default;
  DropMap(const HeightMap& map, const DropKernel& kernel);
  detail::DropView view() const;
  const DropKernel& kernel() const { return *kernel_; }
  const HeightMap& layout() const { return layout_; }
  // Lattice index of the lattice point nearest (x, y), and back.
  void latticeOf(double x, double y, long long& a, long long& b) const;
  Vec2d positionOf(long long a, long long b) const;
  double latticeStep() const { return layout_.spacing / kernel_->sub; }
  float dropAt(long long a, long long b) const { return detail::dropZ(view(), a, b); }
  // Lowers the map under the cutter at tip (a, b, z): map(cell) = min(map(cell), z + h(cell)).
  void stamp(long long a, long long b, float z);
  // The unpadded map (kNoMaterial back to NaN).
  HeightMap heightMap() const;
  std::vector<float>& padded() { return data_; }
  const std::vector<float>& padded() const { return data_; }

 private:
  HeightMap layout_;  // geometry only (z empty)
  const DropKernel* kernel_ = nullptr;
  int pad_ = 0, pitch_ = 0;
  std::vector<float> data_;
};

// Gouge-free tip z for each point: xy are snapped to the lattice (written back), z = max(dropZ on
// the part, floorZ, blankDrop − depthOfCut when `blank` is given). Runs on the CPU or the GPU.
struct DropRequest {
  const DropMap* part = nullptr;
  const DropMap* blank = nullptr;   // optional: limits the depth of cut below the blank
  double depthOfCut = kInf;
  double floorZ = -kInf;            // never below this (table / blank bottom)
};
void dropPoints(const DropRequest& req, std::vector<Vec3d>& pts, Backend backend = Backend::Cpu);
// CUDA twin; throws NotImplementedError when CUDA was not built.
void dropPointsCuda(const DropRequest& req, std::vector<Vec3d>& pts);
// CUDA twin of stamping many CL points into a blank map (order does not matter: a min).
void stampPointsCuda(DropMap& blank, const std::vector<Vec3d>& pts);
void stampPoints(DropMap& blank, const std::vector<Vec3d>& pts, Backend backend = Backend::Cpu);

namespace detail {
// Host halves of the CUDA twin, here so they run on OpenMP threads (.cu host code is serial):
// lattice indices (a, b) per point, and the final z = max(part drop, blank drop − depth of cut,
// floor) with the snapped xy, exactly as dropPoints computes them. zb may be null (no blank).
std::vector<long long> latticeIndices(const DropMap& m, const std::vector<Vec3d>& pts);
// ab: 2 per point, as latticeIndices gives them.
void finishDrops(const DropRequest& req, const long long* ab, const float* zp, const float* zb,
                 std::vector<Vec3d>& pts);
}  // namespace detail

}  // namespace voxcam::planner
