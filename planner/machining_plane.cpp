#include "planner/machining_plane.h"

#include <algorithm>
#include <cmath>

#include "core/errors.h"
#include "core/parallel.h"
#include "planner/plan_buckets.h"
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

namespace {

// Per voxel column (i + nx·j): the highest layer holding a non-zero byte, or -1. Found from the
// top of the column's highest brick that is not outside (topBricks), so it reads a few voxels per
// column; a ray then starts its march just above the highest of its four columns instead of at the
// top of their highest brick (most of the layers castDown would read are zero). The column is
// walked brick by brick: a uniform brick is settled by its tag, an allocated one by its column of
// bytes (SdfGridView::get per voxel, a table read each, was a quarter of the CPU cast).
std::vector<int> topLayers(const SdfGridView& g, const std::vector<int>& top) {
  constexpr int B = kSdfBrick;
  std::vector<int> out(size_t(g.nx) * size_t(g.ny));
  parallelFor(
      g.ny,
      [&](int64_t jj) {
        const int j = int(jj), bj = j / B, lj = j % B;
        for (int i = 0; i < g.nx; ++i) {
          const int bi = i / B;
          int k = -1;
          for (int b = top[size_t(bi) + size_t(g.bx) * size_t(bj)]; b >= 0 && k < 0; --b) {
            const uint32_t t = g.table[bi + g.bx * (bj + g.by * b)];
            if (t == kSdfBrickOutside) continue;
            const int kTop = std::min(b * B + B - 1, g.nz - 1);
            if (t == kSdfBrickInside) {
              k = kTop;
              break;
            }
            const uint8_t* col = g.pool + size_t(t - 2) * (B * B * B) + (i % B) + B * lj;
            for (int lk = kTop - b * B; lk >= 0; --lk)
              if (col[B * B * lk] != 0) {
                k = b * B + lk;
                break;
              }
          }
          out[size_t(i) + size_t(g.nx) * size_t(j)] = k;
        }
      },
      8);
  return out;
}

}  // namespace

HeightMap castHeightMap(const SdfGrid& grid, const MachiningPlane& plane, const HeightMap& layout,
                        const RaycastOptions& opts) {
  if (resolveBackend(opts.backend) == Backend::Cuda)
    return castHeightMapCuda(grid, plane, layout, opts);
  requireVertical(plane);
  HeightMap out = layout;
  const SdfGridView g = grid.view();
  const std::vector<int> top = topBricks(grid);
  const std::vector<int> first = topLayers(g, top);
  const double zTop = plane.p0.z();
  const double zBottom = opts.maxDepth >= 0 ? zTop - opts.maxDepth : grid.spec().origin.z() - grid.spec().voxel;
  const int nx = out.nx;
  // The same crossing as detail::castDown (the CUDA kernel's), from a lower start: marchDown.
  parallelFor(
      int64_t(out.ny),
      [&](int64_t j) {
        for (int i = 0; i < nx; ++i) {
          const Vec2d p = out.position(i, int(j));
          float& z = out.at(i, int(j));
          detail::RayCell c;
          z = std::numeric_limits<float>::quiet_NaN();
          if (!detail::rayCell(g, p.x(), p.y(), c)) continue;
          const int hi = detail::stencilMax(
              g, c, [&](int ii, int jj) { return first[size_t(ii) + size_t(g.nx) * size_t(jj)]; });
          if (hi >= 0) z = detail::marchDown(g, c, hi + 1, zTop, zBottom);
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

// The mesh's highest crossing with vertical lines: its triangles (those with a plan projection)
// binned in plan view, highest first per bucket. A vertical ray is what a general ray query (CGAL's
// AABB tree) spent most of its time generalising: here a point visits one bucket and stops at the
// first triangle whose top is below the best hit.
struct MeshHeights::Impl {
  explicit Impl(const Mesh& mesh) {
    const Aabb box = mesh.bounds();
    double edgeSum = 0;
    tris_ = detail::keptTriangles<Tri>(
        mesh.size(),
        [&](size_t f, Tri& t, double& edge) {
          t.a = mesh.corner(f, 0), t.b = mesh.corner(f, 1), t.c = mesh.corner(f, 2);
          t.det = (t.b.x() - t.a.x()) * (t.c.y() - t.a.y()) -
                  (t.c.x() - t.a.x()) * (t.b.y() - t.a.y());
          if (!(std::abs(t.det) > 0)) return false;  // vertical: its top edge is a neighbour's
          t.x0 = std::min({t.a.x(), t.b.x(), t.c.x()}), t.x1 = std::max({t.a.x(), t.b.x(), t.c.x()});
          t.y0 = std::min({t.a.y(), t.b.y(), t.c.y()}), t.y1 = std::max({t.a.y(), t.b.y(), t.c.y()});
          t.zmax = std::max({t.a.z(), t.b.z(), t.c.z()});
          edge = (t.x1 - t.x0) + (t.y1 - t.y0);
          return true;
        },
        edgeSum);
    if (box.empty() || tris_.empty()) return;
    bucket_ = std::max(edgeSum / (2.0 * double(tris_.size())), 1e-3);
    ox_ = box.min.x(), oy_ = box.min.y();
    // At most ~4 buckets per triangle on average: coarser buckets for very large boxes.
    while ((box.max.x() - ox_) / bucket_ * (box.max.y() - oy_) / bucket_ > 4.0 * double(tris_.size()) + 64)
      bucket_ *= 2;
    nbx_ = std::max(1, int(std::ceil((box.max.x() - ox_) / bucket_)) + 1);
    nby_ = std::max(1, int(std::ceil((box.max.y() - oy_) / bucket_)) + 1);
    detail::buildBucketLists(
        tris_.size(), size_t(nbx_) * size_t(nby_),
        [&](size_t f, auto&& g) {
          const Tri& t = tris_[f];
          for (int j = bj(t.y0), j1 = bj(t.y1); j <= j1; ++j)
            for (int i = bi(t.x0), i1 = bi(t.x1); i <= i1; ++i) g(size_t(i) + size_t(nbx_) * j);
        },
        [&](size_t f) { return tris_[f].zmax; }, start_, items_);
  }

  // Highest z where the vertical line through (x, y) meets the mesh, at most zTop; -inf if none.
  // A line through an edge or a corner counts for every triangle there (slack 1e-12).
  double below(double x, double y, double zTop) const {
    if (tris_.empty()) return -kInf;
    const int i = bi(x), j = bj(y);
    const size_t b = size_t(i) + size_t(nbx_) * j;
    double best = -kInf;
    for (int k = start_[b]; k < start_[b + 1]; ++k) {
      const Tri& t = tris_[size_t(items_[size_t(k)])];
      if (t.zmax <= best) break;
      if (x < t.x0 || x > t.x1 || y < t.y0 || y > t.y1) continue;
      const double u = ((t.b.x() - x) * (t.c.y() - y) - (t.c.x() - x) * (t.b.y() - y)) / t.det;
      const double v = ((t.c.x() - x) * (t.a.y() - y) - (t.a.x() - x) * (t.c.y() - y)) / t.det;
      const double w = 1 - u - v;
      constexpr double kEps = -1e-12;
      if (u < kEps || v < kEps || w < kEps) continue;
      const double z = u * t.a.z() + v * t.b.z() + w * t.c.z();
      if (z <= zTop) best = std::max(best, z);
    }
    return best;
  }

  struct Tri {
    Vec3d a, b, c;
    double det, x0, y0, x1, y1, zmax;
  };
  int bi(double x) const { return std::clamp(int(std::floor((x - ox_) / bucket_)), 0, nbx_ - 1); }
  int bj(double y) const { return std::clamp(int(std::floor((y - oy_) / bucket_)), 0, nby_ - 1); }
  std::vector<Tri, NoInitAllocator<Tri>> tris_;
  double ox_ = 0, oy_ = 0, bucket_ = 1;
  int nbx_ = 1, nby_ = 1;
  std::vector<int> start_, items_;  // CSR: triangles per bucket, highest first
};

MeshHeights::MeshHeights(const Mesh& part) : impl_(std::make_unique<Impl>(part)) {}
MeshHeights::~MeshHeights() = default;
MeshHeights::MeshHeights(MeshHeights&&) noexcept = default;
MeshHeights& MeshHeights::operator=(MeshHeights&&) noexcept = default;
double MeshHeights::below(double x, double y, double zTop) const { return impl_->below(x, y, zTop); }

void refineHeightsOnMesh(HeightMap& top, const Mesh& part, double zStart, Backend backend) {
  (void)backend;  // the buckets live on the host
  refineHeightsOnMesh(top, MeshHeights(part), zStart);
}

void refineHeightsOnMesh(HeightMap& top, const MeshHeights& q, double zStart) {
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
    for (const auto& [di, dj] : {std::pair{1, 0}, std::pair{0, 1}, std::pair{1, 1}, std::pair{1, -1}}) {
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
      const double zh = q.below(xy.x(), xy.y(), zStart);
      if (!std::isfinite(zh)) continue;
      const float zm = float(zh);
      float& z = top.at(i, j);
      z = std::isnan(z) ? zm : std::max(z, zm);
    }
  }, 4);
}

}  // namespace voxcam::planner
