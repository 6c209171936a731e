#include "planner/machining_plane.h"

#include <algorithm>
#include <cmath>

#include "core/errors.h"
#include "core/mesh_query.h"
#include "planner/raycast_impl.h"

namespace voxcam::planner {

MachiningPlane MachiningPlane::above(const Aabb& box, double clearance, double grow,
                                     const Vec3d& normal) {
  if (box.empty()) throw InputError("cannot place a machining plane above an empty box", "plane");
  if (!(normal.norm() > 0)) throw InputError("machining plane normal must not be zero", "plane");
  MachiningPlane pl;
  pl.n = normal.normalized();
  // In-plane axes from the cross products of the machine axes (the paper's X × Y for n = +z).
  const Vec3d ref = std::abs(pl.n.x()) < 0.9 ? Vec3d::UnitX() : Vec3d::UnitY();
  pl.v = pl.n.cross(ref).normalized();
  pl.u = pl.v.cross(pl.n).normalized();
  // Start above the box centre, clear of every corner by `clearance` along n.
  const Vec3d c = box.center();
  double hmax = -kInf;
  for (int k = 0; k < 8; ++k) {
    const Vec3d q(k & 1 ? box.max.x() : box.min.x(), k & 2 ? box.max.y() : box.min.y(),
                  k & 4 ? box.max.z() : box.min.z());
    hmax = std::max(hmax, (q - c).dot(pl.n));
  }
  pl.p0 = c + (hmax + clearance) * pl.n;
  double smin = kInf, tmin = kInf, smax = -kInf, tmax = -kInf;
  for (int k = 0; k < 8; ++k) {
    const Vec3d q(k & 1 ? box.max.x() : box.min.x(), k & 2 ? box.max.y() : box.min.y(),
                  k & 4 ? box.max.z() : box.min.z());
    const Vec2d st = pl.param(q);
    smin = std::min(smin, st.x()), smax = std::max(smax, st.x());
    tmin = std::min(tmin, st.y()), tmax = std::max(tmax, st.y());
  }
  smin -= grow, tmin -= grow, smax += grow, tmax += grow;
  pl.p0 = pl.point(smin, tmin);
  pl.umax = smax - smin;
  pl.vmax = tmax - tmin;
  return pl;
}

Vec3d MachiningPlane::project(const Vec3d& p) const { return p - (p - p0).dot(n) * n; }

Vec2d MachiningPlane::param(const Vec3d& p) const {
  // Eq. 4.3/4.4 solve p = p0 + s u + t v for (s, t); with orthonormal u, v that solution is the
  // projection onto each axis, which stays well conditioned for any normal.
  const Vec3d q = project(p) - p0;
  return {q.dot(u), q.dot(v)};
}

namespace {
void requireVertical(const MachiningPlane& plane) {
  if ((plane.n - Vec3d::UnitZ()).norm() > 1e-12 || (plane.u - Vec3d::UnitX()).norm() > 1e-12)
    throw NotImplementedError("height maps are built for the 3-axis plane (normal +z) only");
}
}  // namespace

HeightMap rayGrid(const MachiningPlane& plane, double spacing) {
  requireVertical(plane);
  if (!(spacing > 0)) throw InputError("ray grid spacing must be positive", "raycast");
  const int nx = int(std::floor(plane.umax / spacing + 1e-9)) + 1;
  const int ny = int(std::floor(plane.vmax / spacing + 1e-9)) + 1;
  return HeightMap(Vec2d(plane.p0.x(), plane.p0.y()), spacing, nx, ny);
}

std::vector<int> topBricks(const SdfGrid& grid) {
  const Vec3i bd = grid.brickDims();
  std::vector<int> top(size_t(bd.x()) * bd.y(), -1);
  const auto& table = grid.table();
  for (int k = 0; k < bd.z(); ++k)
    for (int j = 0; j < bd.y(); ++j)
      for (int i = 0; i < bd.x(); ++i)
        if (table[size_t(i) + size_t(bd.x()) * (j + size_t(bd.y()) * k)] != SdfGrid::kOutside)
          top[size_t(i) + size_t(bd.x()) * j] = k;
  return top;
}

HeightMap castHeightMap(const SdfGrid& grid, const MachiningPlane& plane, const HeightMap& layout,
                        const RaycastOptions& opts) {
  if (resolveBackend(opts.backend) == Backend::Cuda)
    return castHeightMapCuda(grid, plane, layout, opts);
  requireVertical(plane);
  HeightMap out = layout;
  const SdfGridView g = grid.view();
  const std::vector<int> top = topBricks(grid);
  const double zTop = plane.p0.z();
  const double zBottom = opts.maxDepth >= 0 ? zTop - opts.maxDepth : grid.spec().origin.z() - grid.spec().voxel;
  const int nx = out.nx;
  parallelFor(
      int64_t(out.ny),
      [&](int64_t j) {
        for (int i = 0; i < nx; ++i) {
          const Vec2d p = out.position(i, int(j));
          out.at(i, int(j)) = detail::castDown(g, top.data(), p.x(), p.y(), zTop, zBottom);
        }
      },
      8);
  return out;
}

#if !defined(VOXCAM_HAVE_CUDA)
HeightMap castHeightMapCuda(const SdfGrid&, const MachiningPlane&, const HeightMap&,
                            const RaycastOptions&) {
  throw NotImplementedError("ray casting on CUDA: this build has no CUDA kernels");
}
#endif

void refineHeightsOnMesh(HeightMap& top, const Mesh& part, double zStart, Backend backend) {
  const MeshQuery q(part);
  (void)backend;  // CGAL's tree lives on the host
  // Only cells near a sharp feature need the mesh: next to air (a silhouette edge), next to a
  // step steeper than 45°, or where the surface bends by more than a quarter spacing across one
  // cell (a crease). Smooth stretches keep the voxel height, which is accurate there, and a CGAL
  // ray per cell of a million-triangle part would cost seconds.
  const HeightMap src = top;
  const double s = top.spacing;
  auto sharp = [&](int i, int j) {
    const float z = src.at(i, j);
    for (int dj = -1; dj <= 1; ++dj)
      for (int di = -1; di <= 1; ++di) {
        const int a = i + di, b = j + dj;
        if (a < 0 || b < 0 || a >= src.nx || b >= src.ny) continue;
        const float n = src.at(a, b);
        if (std::isnan(n) != std::isnan(z)) return true;
        if (!std::isnan(n) && std::abs(n - z) > s * std::max(std::abs(di), std::abs(dj)) * 1.0)
          return true;
      }
    if (std::isnan(z)) return false;
    for (const auto [di, dj] : {std::pair{1, 0}, std::pair{0, 1}, std::pair{1, 1}, std::pair{1, -1}}) {
      const int a0 = i - di, b0 = j - dj, a1 = i + di, b1 = j + dj;
      if (a0 < 0 || b0 < 0 || a1 >= src.nx || b1 >= src.ny || b0 >= src.ny || b1 < 0) continue;
      const float z0 = src.at(a0, b0), z1 = src.at(a1, b1);
      if (!std::isnan(z0) && !std::isnan(z1) && std::abs(z0 + z1 - 2 * z) > 0.25 * s) return true;
    }
    return false;
  };
  parallelFor(top.ny, [&](int64_t jj) {
    const int j = int(jj);
    for (int i = 0; i < top.nx; ++i) {
      if (!sharp(i, j)) continue;
      const Vec2d xy = top.position(i, j);
      const double t = q.rayHit(Vec3d(xy.x(), xy.y(), zStart), Vec3d(0, 0, -1));
      if (!std::isfinite(t)) continue;
      const float zm = float(zStart - t);
      float& z = top.at(i, j);
      z = std::isnan(z) ? zm : std::max(z, zm);
    }
  }, 4);
}

}  // namespace voxcam::planner
