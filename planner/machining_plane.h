#pragma once
// The virtual machining plane of Tarbutton et al. 2013, section 4.1, and the ray casting that turns
// part and blank voxel models into HeightMaps of their top surfaces.
//
// The plane is a point P0 above the part and a unit normal n (the tool axis, +z for 3-axis work)
// with in-plane axes u, v. The part's bounding box is projected onto it (eq. 4.1), each projection
// expressed in the plane's parameters s, t (eq. 4.2–4.4), and P0 moved to the minimum (s, t) so
// the bounded plane spans [0, umax] × [0, vmax]. Rays leave a grid on that rectangle along −n.
#include <memory>

#include "core/height_map.h"
#include "core/mesh.h"
#include "core/math.h"
#include "core/parallel.h"
#include "core/sdf_grid.h"

namespace voxcam::planner {

struct MachiningPlane {
  Vec3d p0 = Vec3d::Zero();     // origin after bounding: the projected box corner at min (s, t)
  Vec3d n = Vec3d::UnitZ();     // unit normal, pointing away from the part (tool axis)
  Vec3d u = Vec3d::UnitX(), v = Vec3d::UnitY();  // unit in-plane axes, u × v = n
  double umax = 0, vmax = 0;    // bounded extent along u and v, mm

  // Plane at height `clearance` mm above `box` along n (n = +z by default), bounded by the box's
  // projection grown by `grow` mm on every side (e.g. the tool radius). Throws InputError for an
  // empty box or a zero normal.
  static MachiningPlane above(const Aabb& box, double clearance, double grow = 0,
                              const Vec3d& normal = Vec3d::UnitZ());
  Vec3d project(const Vec3d& p) const;  // eq. 4.1: p − ((p − p0)·n) n
  Vec2d param(const Vec3d& p) const;    // eq. 4.3/4.4: (s, t) of p's projection
  Vec3d point(double s, double t) const { return p0 + s * u + t * v; }  // eq. 4.2
  double heightOf(const Vec3d& p) const { return (p - p0).dot(n); }     // signed distance along n
};

struct RaycastOptions {
  double spacing = 0;        // ray grid spacing, mm; 0: the grid's voxel
  double maxDepth = -1;      // mm below the plane to give up; < 0: through the whole grid
  Backend backend = Backend::Cpu;
};

// The ray grid's HeightMap layout for a plane (heights NaN): cell (i, j) at p0 + s·i·u + s·j·v.
// Only the 3-axis plane (n = +z, u = x, v = y) maps to HeightMap's xy frame; others throw
// NotImplementedError.
HeightMap rayGrid(const MachiningPlane& plane, double spacing);

// Casts one ray per cell of `layout` along −z from the plane into `grid` and stores the z of the
// first crossing of the 128 level (NaN where the ray misses). Along a vertical ray the trilinear
// field (eq. 4.6) is linear inside each voxel cell, so the paper's bisection to 128 ± tol is
// replaced by the cell's exact root (the limit of the bisection); uniform-outside bricks above the
// surface are skipped a brick column at a time.
HeightMap castHeightMap(const SdfGrid& grid, const MachiningPlane& plane, const HeightMap& layout,
                        const RaycastOptions& opts = {});
// CUDA twin (raycast_cuda.cu); throws NotImplementedError when CUDA was not built.
HeightMap castHeightMapCuda(const SdfGrid& grid, const MachiningPlane& plane,
                            const HeightMap& layout, const RaycastOptions& opts = {});

// Makes a voxel height map exact where the part has sharp features: each cell takes the higher of
// its voxel height and the mesh's own first hit along −z from zStart (the highest crossing of the
// vertical line with a triangle, found through plan-view buckets; a CGAL ray query before). The voxel
// model rounds convex edges down by a fraction of a voxel (its trilinear iso-surface cuts the
// corner), which a drop would turn into a gouge of the real edge; it fills concave corners up,
// which only leaves stock. Cells the voxel model misses but the mesh hits take the mesh height.
// Only cells at sharp features are re-cast (next to air, a step over 45° or a crease; see the
// code): elsewhere the voxel height is accurate and the mesh query would only cost time.
void refineHeightsOnMesh(HeightMap& top, const Mesh& part, double zStart, Backend backend);

// The part's triangles (those with a plan projection) binned in plan view, highest first per
// bucket, for refineHeightsOnMesh's vertical queries: built once on all threads, and reusable,
// so a plan can build it on another thread while the part is voxelized.
class MeshHeights {
 public:
  explicit MeshHeights(const Mesh& part);
  ~MeshHeights();
  MeshHeights(MeshHeights&&) noexcept;
  MeshHeights& operator=(MeshHeights&&) noexcept;
  // Highest z where the vertical line through (x, y) meets the mesh, at most zTop; -inf if none.
  double below(double x, double y, double zTop) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};
// The same with the buckets built beforehand.
void refineHeightsOnMesh(HeightMap& top, const MeshHeights& hits, double zStart);

// Per brick column (bx + BX·by) the index of its highest brick that is not uniform-outside, or −1:
// the raycast's skip table, shared with the CUDA path.
std::vector<int> topBricks(const SdfGrid& grid);

}  // namespace voxcam::planner
