#include "planner/mesh_drop.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "core/errors.h"
#include "core/step_laps.h"
#include "planner/mesh_drop_device.h"
#include "planner/plan_buckets.h"

namespace voxcam::planner {

namespace {

// The slab about axis n (unit) through s of radius r and extent [hlo, hhi] along n, padded
// outward by far more than the rounding of the sums that bounded it.
detail::MeshDropSlab paddedSlab(const Vec3d& n, const Vec3d& s, double r, double hlo, double hhi) {
  const double pad = 1e-9 * (1 + r + s.cwiseAbs().maxCoeff());
  return {s.x(), s.y(), s.z(), n.x(), n.y(), n.z(), r + pad, hlo - pad, hhi + pad};
}

// The slab about axis n (unit) through s holding the corners corner(0..n−1) (paddedSlab).
template <typename Corner>
detail::MeshDropSlab slabOf(const Vec3d& n, const Vec3d& s, int count, Corner&& corner) {
  double r2 = 0, hlo = kInf, hhi = -kInf;
  for (int k = 0; k < count; ++k) {
    const Vec3d w = corner(k) - s;
    const double h = w.dot(n);
    hlo = std::min(hlo, h), hhi = std::max(hhi, h);
    r2 = std::max(r2, (w - h * n).squaredNorm());
  }
  return paddedSlab(n, s, std::sqrt(r2), hlo, hhi);
}

}  // namespace

bool MeshDrop::supports(const Cutter& c) {
  if (c.kind() == CutterKind::Ball || c.kind() == CutterKind::Flat) return true;
  // Convex unless a bottom cone meets a shallower upper cone at a kink (no torus between them:
  // with one, Cutter requires β1 + β2 <= 90°).
  const CutterParams& p = c.params();
  const bool upperCone = p.L > 0 && p.beta2 > 0;
  return p.R2 > 0 || !upperCone || p.beta1 + p.beta2 <= kPi / 2 * (1 + 1e-12);
}

namespace detail {

MeshDropShape meshDropShape(const Cutter& c) {
  if (c.kind() == CutterKind::Ball) return MeshDropShape::Ball;
  if (c.kind() == CutterKind::Flat) return MeshDropShape::Flat;
  return MeshDropShape::Profile;
}

MeshDropProfile meshDropProfile(const Cutter& c) {
  // The breakpoints of eq. 4.7 as core/cutter.cpp's init() computes them.
  const CutterParams& q = c.params();
  const double sinB1 = std::sin(q.beta1), cosB1 = std::cos(q.beta1);
  const double sinB2 = std::sin(q.beta2), cosB2 = std::cos(q.beta2);
  const double z1 = q.R1 * std::tan(q.beta1);
  MeshDropProfile p;
  p.r1 = q.R1;
  p.k1 = std::tan(q.beta1);
  p.R2 = q.R2;
  p.cr = q.R1 - q.R2 * sinB1;
  p.cz = z1 + q.R2 * cosB1;
  p.s1 = sinB1;
  p.s2 = cosB2;
  // β1 + β2 may exceed 90° by Cutter's rounding slack: the torus is then empty, not folded.
  p.r2 = std::max(q.R1 + q.R2 * (cosB2 - sinB1), p.r1);
  p.z2 = std::max(z1 + q.R2 * (cosB1 - sinB2), z1);
  p.R = c.radius();
  p.zTop = c.profileHeight();
  // The upper cone's slope, cot β2; without one (the profile ends at r2) only a rim is beyond.
  p.k3 = p.R > p.r2 && q.beta2 > 0 ? cosB2 / sinB2 : 1e300;
  return p;
}

}  // namespace detail

MeshDrop::MeshDrop(const Mesh& mesh, const Cutter& cutter) {
  if (!supports(cutter))
    throw InputError("exact mesh drop needs a convex cutter profile, not " + cutter.describe() +
                         " (its upper cone is shallower than its bottom cone)",
                     "planner");
  shape_ = detail::meshDropShape(cutter);
  profile_ = detail::meshDropProfile(cutter);
  radius_ = cutter.radius();
  Aabb box = mesh.bounds();
  if (box.empty()) throw InputError("exact mesh drop on an empty mesh", "planner");
  double edgeSum = 0;
  tris_ = detail::keptTriangles<detail::MeshDropTri>(
      mesh.size(),
      [&](size_t f, detail::MeshDropTri& t, double& edge) {
        const Vec3d a = mesh.corner(f, 0), b = mesh.corner(f, 1), c = mesh.corner(f, 2);
        Vec3d n = (b - a).cross(c - a);
        const double len = n.norm();
        if (!(len > 0)) return false;
        n /= len;
        // A closed part is first touched from above on faces that look up, or on their edges
        // and corners; faces looking down are reached only through material.
        if (n.z() < -1e-9) return false;
        if (!(n.z() > 1e-12)) n = Vec3d::Zero();
        t.ax = a.x(), t.ay = a.y(), t.az = a.z();
        t.bx = b.x(), t.by = b.y(), t.bz = b.z();
        t.cx = c.x(), t.cy = c.y(), t.cz = c.z();
        t.nx = n.x(), t.ny = n.y(), t.nz = n.z();
        t.x0 = std::min({a.x(), b.x(), c.x()}), t.x1 = std::max({a.x(), b.x(), c.x()});
        t.y0 = std::min({a.y(), b.y(), c.y()}), t.y1 = std::max({a.y(), b.y(), c.y()});
        t.zmax = std::max({a.z(), b.z(), c.z()});
        edge = (t.x1 - t.x0) + (t.y1 - t.y0);
        return true;
      },
      edgeSum);
  // Buckets about the size of a triangle and no smaller than a tenth of the cutter: a query
  // visits (2R / bucket + 1)² buckets, a triangle sits in a few.
  const double typical = tris_.empty() ? 1.0 : edgeSum / (2.0 * double(tris_.size()));
  bucket_ = std::max({typical, 0.1 * radius_, 1e-3});
  origin_ = Vec2d(box.min.x(), box.min.y());
  nbx_ = std::max(1, int(std::ceil((box.max.x() - box.min.x()) / bucket_)) + 1);
  nby_ = std::max(1, int(std::ceil((box.max.y() - box.min.y()) / bucket_)) + 1);
  auto bi = [&](double x) {
    return std::clamp(int(std::floor((x - origin_.x()) / bucket_)), 0, nbx_ - 1);
  };
  auto bj = [&](double y) {
    return std::clamp(int(std::floor((y - origin_.y()) / bucket_)), 0, nby_ - 1);
  };
  detail::buildBucketLists(
      tris_.size(), size_t(nbx_) * size_t(nby_),
      [&](size_t f, auto&& g) {
        const detail::MeshDropTri& t = tris_[f];
        for (int j = bj(t.y0), j1 = bj(t.y1); j <= j1; ++j)
          for (int i = bi(t.x0), i1 = bi(t.x1); i <= i1; ++i) g(size_t(i) + size_t(nbx_) * j);
      },
      [&](size_t f) { return tris_[f].zmax; }, start_, items_);
  // The tops beside the lists, so the pruning tests read contiguous memory, not the triangles.
  itemTop_.resize(items_.size());
  for (size_t k = 0; k < items_.size(); ++k) itemTop_[k] = tris_[size_t(items_[k])].zmax;
  bucketTop_.assign(size_t(nbx_) * nby_, -kInf);
  for (size_t b = 0; b + 1 < start_.size(); ++b)
    if (start_[b] < start_[b + 1]) bucketTop_[b] = itemTop_[size_t(start_[b])];
  // The slabs of meshDropZ's skip test: per triangle about its own plane and the smallest of the
  // spheres about its centroid and edge midpoints; per bucket about its items' summed normals
  // (their area-weighted mean) and the centre of their box. A bucket of opposed walls and nothing
  // else gets an endless slab that never skips.
  auto corner = [](const detail::MeshDropTri& t, int k) {
    const double* c = &t.ax + 3 * k;
    return Vec3d(c[0], c[1], c[2]);
  };
  triSlab_.resize(tris_.size());
  parallelFor(
      int64_t(tris_.size()),
      [&](int64_t f) {
        const detail::MeshDropTri& t = tris_[size_t(f)];
        const Vec3d a = corner(t, 0), b = corner(t, 1), c = corner(t, 2);
        const Vec3d n = (b - a).cross(c - a).normalized();
        const Vec3d centres[4] = {(a + b + c) / 3, 0.5 * (a + b), 0.5 * (b + c), 0.5 * (c + a)};
        double bestR2 = kInf;
        Vec3d s = centres[0];
        for (const Vec3d& m : centres) {
          const double r2 =
              std::max({(a - m).squaredNorm(), (b - m).squaredNorm(), (c - m).squaredNorm()});
          if (r2 < bestR2) bestR2 = r2, s = m;
        }
        triSlab_[size_t(f)] = slabOf(n, s, 3, [&](int k) { return corner(t, k); });
      },
      4096);
  // Per bucket: about its triangles' mean unit normal through the centre of their box.
  constexpr detail::MeshDropSlab kEndless = {0, 0, 0, 0, 0, 1, kInf, -kInf, kInf};
  bucketSlab_.resize(bucketTop_.size());
  parallelFor(
      int64_t(bucketTop_.size()),
      [&](int64_t b) {
        const int k0 = start_[size_t(b)], k1 = start_[size_t(b) + 1];
        Vec3d n = Vec3d::Zero(), lo = Vec3d::Constant(kInf), hi = Vec3d::Constant(-kInf);
        for (int k = k0; k < k1; ++k) {
          const size_t f = size_t(items_[size_t(k)]);
          n += Vec3d(triSlab_[f].nx, triSlab_[f].ny, triSlab_[f].nz);
          const detail::MeshDropTri& t = tris_[f];
          lo = lo.cwiseMin(Vec3d(t.x0, t.y0, std::min({t.az, t.bz, t.cz})));
          hi = hi.cwiseMax(Vec3d(t.x1, t.y1, t.zmax));
        }
        const double len = n.norm();
        if (k1 == k0 || !(len > 0)) {
          bucketSlab_[size_t(b)] = kEndless;
          return;
        }
        bucketSlab_[size_t(b)] = slabOf(n / len, 0.5 * (lo + hi), 3 * (k1 - k0), [&](int c) {
          return corner(tris_[size_t(items_[size_t(k0 + c / 3)])], c % 3);
        });
      },
      256);
  // Per block: about its buckets' mean axis, holding their cylinders (a cylinder's points are
  // c + u + h·m, |u| <= r across m, h in [hlo, hhi]: along n within r·|m × n| + h·(m·n) of c's,
  // across n within r + max|h|·|m × n| of c's).
  constexpr int kB = detail::kMeshDropBlock;
  nBlockX_ = (nbx_ + kB - 1) / kB;
  const int nBlockY = (nby_ + kB - 1) / kB;
  blockTop_.assign(size_t(nBlockX_) * nBlockY, -kInf);
  blockSlab_.resize(blockTop_.size());
  parallelFor(
      int64_t(blockTop_.size()),
      [&](int64_t k) {
        const int i0 = int(k % nBlockX_) * kB, j0 = int(k / nBlockX_) * kB;
        const int i1 = std::min(nbx_, i0 + kB), j1 = std::min(nby_, j0 + kB);
        Vec3d n = Vec3d::Zero(), lo = Vec3d::Constant(kInf), hi = Vec3d::Constant(-kInf);
        bool endless = false;
        double& top = blockTop_[size_t(k)];
        for (int j = j0; j < j1; ++j)
          for (int i = i0; i < i1; ++i) {
            const size_t b = size_t(i) + size_t(nbx_) * j;
            if (start_[b] == start_[b + 1]) continue;
            const detail::MeshDropSlab& q = bucketSlab_[b];
            top = std::max(top, bucketTop_[b]);
            endless = endless || !(q.r < kInf);
            n += Vec3d(q.nx, q.ny, q.nz);
            lo = lo.cwiseMin(Vec3d(q.sx, q.sy, q.sz)), hi = hi.cwiseMax(Vec3d(q.sx, q.sy, q.sz));
          }
        const double len = n.norm();
        if (endless || !(len > 0)) {
          blockSlab_[size_t(k)] = kEndless;
          return;
        }
        n /= len;
        const Vec3d s = 0.5 * (lo + hi);
        double r = 0, hlo = kInf, hhi = -kInf;
        for (int j = j0; j < j1; ++j)
          for (int i = i0; i < i1; ++i) {
            const size_t b = size_t(i) + size_t(nbx_) * j;
            if (start_[b] == start_[b + 1]) continue;
            const detail::MeshDropSlab& q = bucketSlab_[b];
            const Vec3d m(q.nx, q.ny, q.nz), w = Vec3d(q.sx, q.sy, q.sz) - s;
            const double a = m.dot(n), sine = m.cross(n).norm(), h = w.dot(n);
            const double hm = std::max(std::abs(q.hlo), std::abs(q.hhi));
            hlo = std::min(hlo, h - q.r * sine + std::min(q.hlo * a, q.hhi * a));
            hhi = std::max(hhi, h + q.r * sine + std::max(q.hlo * a, q.hhi * a));
            r = std::max(r, (w - h * n).norm() + q.r + hm * sine);
          }
        blockSlab_[size_t(k)] = paddedSlab(n, s, r, hlo, hhi);
      },
      16);
}

MeshDrop::~MeshDrop() = default;

detail::MeshDropView MeshDrop::view() const {
  detail::MeshDropView v;
  v.tris = tris_.data();
  v.start = start_.data();
  v.items = items_.data();
  v.itemTop = itemTop_.data();
  v.bucketTop = bucketTop_.data();
  v.triSlab = triSlab_.data();
  v.bucketSlab = bucketSlab_.data();
  v.blockTop = blockTop_.data();
  v.blockSlab = blockSlab_.data();
  v.nBlockX = nBlockX_;
  v.nTris = tris_.size();
  v.nItems = items_.size();
  v.ox = origin_.x(), v.oy = origin_.y();
  v.bucket = bucket_;
  v.radius = radius_;
  v.nbx = nbx_, v.nby = nby_;
  v.shape = shape_;
  v.profile = profile_;
  return v;
}

double MeshDrop::dropZ(double x, double y, double atLeast) const {
  return detail::meshDropZ(view(), x, y, atLeast);
}

void MeshDrop::prepareDevice() const {
  if (!cudaAvailable()) return;
  const std::lock_guard<std::mutex> lock(deviceMu_);
  try {
    if (!device_) device_ = std::make_unique<detail::MeshDropDevice>(view());
  } catch (const Error&) {
    throw;
  } catch (const std::runtime_error& e) {
    throw ResourceError(e.what(), "exact mesh drop --backend cuda");
  }
}

void MeshDrop::checkPoints(const double* xy, const double* atLeast, size_t n) {
  // The first bad point (by index, on all threads: a batch is most of a plan's CL points).
  std::atomic<size_t> bad{n};
  parallelFor(int64_t((n + 4095) / 4096), [&](int64_t b) {
    for (size_t k = size_t(b) * 4096, k1 = std::min(n, k + 4096); k < k1; ++k)
      if (!std::isfinite(xy[2 * k]) || !std::isfinite(xy[2 * k + 1]) ||
          (atLeast && std::isnan(atLeast[k]))) {
        size_t cur = bad.load();
        while (k < cur && !bad.compare_exchange_weak(cur, k)) {
        }
        return;
      }
  }, 4);
  if (bad.load() < n)
    throw InputError("exact mesh drop at a non-finite point (point " + std::to_string(bad.load()) +
                         ")",
                     "planner");
}

bool MeshDrop::onDevice(size_t n, Backend backend) const {
  if (backend == Backend::Cuda)
    return resolveBackend(Backend::Cuda) == Backend::Cuda;  // UsageError without a device
  if (backend == Backend::Auto && cudaAvailable()) {
    const std::lock_guard<std::mutex> lock(deviceMu_);
    return device_ || n >= kCudaMinBatch;
  }
  return false;
}

namespace {

// perPoint(shape, k) for every k in [0, n), the cutter's shape chosen once outside the loop (as
// std::integral_constant<MeshDropShape, ...>): blocks of kBlock points scheduled two at a time
// (parallelFor), so a thread keeps runs of neighbouring points (a pass's) and their triangles in
// its cache. dropMany's and belowMany's host loops.
template <typename F>
void forPointsByShape(detail::MeshDropShape shape, size_t n, const F& perPoint) {
  constexpr int64_t kBlock = 32;
  const auto run = [&](auto tag) {
    parallelFor(
        (int64_t(n) + kBlock - 1) / kBlock,
        [&](int64_t blk) {
          const int64_t end = std::min(int64_t(n), (blk + 1) * kBlock);
          for (int64_t k = blk * kBlock; k < end; ++k) perPoint(tag, k);
        },
        2);
  };
  using Shape = detail::MeshDropShape;
  if (shape == Shape::Ball)
    run(std::integral_constant<Shape, Shape::Ball>());
  else if (shape == Shape::Flat)
    run(std::integral_constant<Shape, Shape::Flat>());
  else
    run(std::integral_constant<Shape, Shape::Profile>());
}

}  // namespace

void MeshDrop::belowMany(const double* xy, const double* level, size_t n, uint8_t* below,
                         Backend backend) const {
  if (n == 0) return;
  if (!xy || !level || !below)
    throw InputError("exact mesh drop: no point or result array", "planner");
  checkPoints(xy, level, n);
  // The search starts a little below the level: the skip tests drop only triangles that cannot
  // lift the tip above the bound up to their rounding (far below this margin), so the result is
  // below the level exactly when the drop is. (Started an ulp below, a triangle whose drop is
  // the level itself was skipped by that rounding.)
  const auto boundOf = [&](size_t k) { return level[k] - (1e-6 + 1e-9 * std::abs(level[k])); };
  if (onDevice(n, backend)) {
    std::vector<double> bound(n), z(n);
    parallelFor(
        int64_t(n), [&](int64_t k) { bound[size_t(k)] = boundOf(size_t(k)); }, 4096);
    dropMany(xy, bound.data(), n, z.data(), Backend::Cuda);
    parallelFor(
        int64_t(n), [&](int64_t k) { below[k] = z[size_t(k)] < level[k]; }, 4096);
    return;
  }
  const detail::MeshDropView v = view();
  forPointsByShape(shape_, n, [&](auto shape, int64_t k) {
    constexpr detail::MeshDropShape S = decltype(shape)::value;
    below[k] = detail::meshDropZFor<S, true>(v, xy[2 * k], xy[2 * k + 1], boundOf(size_t(k)),
                                             level[k]) < level[k];
  });
}

void MeshDrop::dropMany(const double* xy, const double* atLeast, size_t n, double* z,
                        Backend backend) const {
  if (n == 0) return;
  if (!xy || !z) throw InputError("exact mesh drop: no point or result array", "planner");
  checkPoints(xy, atLeast, n);
  const bool cuda = onDevice(n, backend);
  if (!cuda) {
    const detail::MeshDropView v = view();
    forPointsByShape(shape_, n, [&](auto shape, int64_t k) {
      constexpr detail::MeshDropShape S = decltype(shape)::value;
      z[k] = detail::meshDropZFor<S>(v, xy[2 * k], xy[2 * k + 1], atLeast ? atLeast[k] : -kInf);
    });
    return;
  }
  const std::lock_guard<std::mutex> lock(deviceMu_);
  try {
    if (!device_) device_ = std::make_unique<detail::MeshDropDevice>(view());
    device_->drop(xy, atLeast, n, z);
  } catch (const Error&) {
    throw;
  } catch (const std::runtime_error& e) {
    throw ResourceError(e.what(), "exact mesh drop --backend cuda");
  }
}

namespace {

// Whether the second difference `here` at a cell is a convex kink: below the smooth background
// (the smaller in size of the second differences l and r two rays away, either NaN where a
// sample is missing) by more than tol.
bool convexKink(double here, double l, double r, double tol) {
  double bg = 0;
  if (!std::isnan(l) && !std::isnan(r))
    bg = std::abs(l) < std::abs(r) ? l : r;
  else if (!std::isnan(l) || !std::isnan(r))
    bg = std::isnan(l) ? r : l;
  return here - std::min(bg, 0.0) < -tol;
}

// Whether a ball of radius R misses the contact on a steep cell by more than tol: the gap's
// bend, (1 + m²)^{3/2}/R along the slope m plus the surface's convex bend −minCurv, over a
// quarter spacing squared (see sharpCellGeneral).
bool ballMissesTol(double m2, double minCurv, double s, double R, double tol) {
  const double bend = std::pow(1 + m2, 1.5) / R - minCurv;
  return 0.25 * s * s * bend > tol;
}

// One cell of sharpCells, every sample bounds-checked: the reference, and the border cells.
bool sharpCellGeneral(const HeightMap& top, int i, int j, double tol, double ballRadius) {
  const double s = top.spacing;
  const float z = top.at(i, j);
  bool sharp = false, steep = false;
  for (int dj = -1; dj <= 1 && !sharp; ++dj)
    for (int di = -1; di <= 1 && !sharp; ++di) {
      const int a = i + di, b = j + dj;
      if (a < 0 || b < 0 || a >= top.nx || b >= top.ny) continue;
      const float n = top.at(a, b);
      if (std::isnan(n) != std::isnan(z))
        sharp = true;  // silhouette
      else if (!std::isnan(n) && std::abs(n - z) > s * std::max(std::abs(di), std::abs(dj)))
        steep = true;  // steeper than 45° (35° on a diagonal)
    }
  // Second differences along the four directions (NaN where a sample is missing) and the
  // most convex bend per unit length² among them.
  double minCurv = 0;  // ≤ 0: most negative z'' (convex) seen at this cell
  if (!sharp && !std::isnan(z))
    for (const auto& dir : {std::pair{1, 0}, std::pair{0, 1}, std::pair{1, 1}, std::pair{1, -1}}) {
      // Plain ints, not a structured binding: clang 14 (the fuzz build) cannot capture
      // structured bindings in the lambda below.
      const int di = dir.first, dj = dir.second;
      // Second difference at i + k·d; NaN where a sample is missing.
      auto d2 = [&](int k) -> double {
        const int a0 = i + (k - 1) * di, b0 = j + (k - 1) * dj, a1 = i + (k + 1) * di,
                  b1 = j + (k + 1) * dj;
        if (std::min(a0, a1) < 0 || std::max(a0, a1) >= top.nx || std::min(b0, b1) < 0 ||
            std::max(b0, b1) >= top.ny)
          return std::numeric_limits<double>::quiet_NaN();
        return double(top.at(a0, b0)) + top.at(a1, b1) - 2.0 * top.at(i + k * di, j + k * dj);
      };
      const double here = d2(0);
      if (std::isnan(here)) continue;
      minCurv = std::min(minCurv, here / (s * s * (di * di + dj * dj)));
      // A convex kink between rays k and k + 1 shows at both as a second difference of at
      // least the height it rises above them, on top of the smooth curvature that rays two
      // away carry too (the smaller of the two: the other may see a second kink). Smooth
      // bending alone (∝ s²) and concave creases (the cutter rests beside them) are left to
      // the height map.
      if (convexKink(here, d2(-2), d2(2), tol)) sharp = true;
    }
  if (!sharp && steep && !std::isnan(z) && ballRadius > 0) {
    // A steep but smooth stretch under a ball: the map drop misses the contact by the gap
    // between ball and surface at the nearest ray, ≤ (s²/4)·(gap's largest second
    // derivative) for a contact at most s/√2 from a ray: the ball's lower surface bends
    // by (1 + m²)^{3/2}/R along the slope m, a convex surface adds its own bend. Where that
    // stays within tol the map's own bound holds and the cell is not sharp.
    auto at = [&](int a, int b) {
      a = std::clamp(a, 0, top.nx - 1), b = std::clamp(b, 0, top.ny - 1);
      const float v = top.at(a, b);
      return std::isnan(v) ? double(z) : double(v);
    };
    double m2 = 0;  // slope², the largest of the central gradient and every secant
    const double gx = (at(i + 1, j) - at(i - 1, j)) / (2 * s);
    const double gy = (at(i, j + 1) - at(i, j - 1)) / (2 * s);
    m2 = gx * gx + gy * gy;
    for (int dj = -1; dj <= 1; ++dj)
      for (int di = -1; di <= 1; ++di) {
        if (di == 0 && dj == 0) continue;
        const double dz = at(i + di, j + dj) - z;
        m2 = std::max(m2, dz * dz / (s * s * (di * di + dj * dj)));
      }
    steep = ballMissesTol(m2, minCurv, s, ballRadius, tol);
  }
  return sharp || steep;
}

// The same cell where every sample it reads lies on the map (3 cells from each edge), with
// the same arithmetic in the same order (bit-identical, SharpCells.InteriorMatchesReference):
// pointer offsets instead of bounds-checked reads, an early out once the cell is sharp, and
// the curvature divisions only where the steep test needs them. 66 → 20 ms on 2 cores.
bool sharpCellInterior(const float* p, ptrdiff_t row, double s, double tol, double ballRadius) {
  const float z = p[0];
  if (std::isnan(z)) {  // air: sharp when next to material (the silhouette)
    for (int dj = -1; dj <= 1; ++dj)
      for (int di = -1; di <= 1; ++di)
        if (!std::isnan(p[di + dj * row])) return true;
    return false;
  }
  bool steep = false;
  for (int dj = -1; dj <= 1; ++dj)
    for (int di = -1; di <= 1; ++di) {
      if (di == 0 && dj == 0) continue;
      const float n = p[di + dj * row];
      if (std::isnan(n)) return true;  // silhouette
      // s · max(|di|, |dj|) = s for every neighbour.
      if (std::abs(n - z) > s) steep = true;
    }
  constexpr int kDirs[4][2] = {{1, 0}, {0, 1}, {1, 1}, {1, -1}};
  double here[4];
  for (int d = 0; d < 4; ++d) {
    const ptrdiff_t off = kDirs[d][0] + kDirs[d][1] * row;
    auto d2 = [&](int k) -> double {
      return double(p[(k - 1) * off]) + p[(k + 1) * off] - 2.0 * p[k * off];
    };
    here[d] = d2(0);  // finite: the cell and its neighbours are
    if (convexKink(here[d], d2(-2), d2(2), tol)) return true;
  }
  if (!steep || ballRadius <= 0) return steep;
  double minCurv = 0;
  for (int d = 0; d < 4; ++d) {
    const int di = kDirs[d][0], dj = kDirs[d][1];
    minCurv = std::min(minCurv, here[d] / (s * s * (di * di + dj * dj)));
  }
  const double gx = (double(p[1]) - double(p[-1])) / (2 * s);
  const double gy = (double(p[row]) - double(p[-row])) / (2 * s);
  double m2 = gx * gx + gy * gy;
  for (int dj = -1; dj <= 1; ++dj)
    for (int di = -1; di <= 1; ++di) {
      if (di == 0 && dj == 0) continue;
      const double dz = double(p[di + dj * row]) - z;
      m2 = std::max(m2, dz * dz / (s * s * (di * di + dj * dj)));
    }
  return ballMissesTol(m2, minCurv, s, ballRadius, tol);
}

std::vector<uint8_t> sharpCellsImpl(const HeightMap& top, double tol, double ballRadius,
                                    bool interiorPath) {
  const int nx = top.nx, ny = top.ny;
  std::vector<uint8_t> out(size_t(nx) * size_t(ny), 0);
  constexpr int kM = 3;  // the farthest sample a cell reads, in cells along an axis
  parallelFor(
      ny,
      [&](int64_t jj) {
        const int j = int(jj);
        uint8_t* o = out.data() + size_t(nx) * size_t(j);
        const bool rowInside = interiorPath && j >= kM && j < ny - kM;
        const float* zr = top.z.data() + size_t(nx) * size_t(j);
        for (int i = 0; i < nx; ++i)
          o[i] = rowInside && i >= kM && i < nx - kM
                     ? sharpCellInterior(zr + i, nx, top.spacing, tol, ballRadius)
                     : sharpCellGeneral(top, i, j, tol, ballRadius);
      },
      8);
  return out;
}

}  // namespace

std::vector<uint8_t> sharpCells(const HeightMap& top, double tol, double ballRadius) {
  return sharpCellsImpl(top, tol, ballRadius, true);
}

namespace detail {
std::vector<uint8_t> sharpCellsReference(const HeightMap& top, double tol, double ballRadius) {
  return sharpCellsImpl(top, tol, ballRadius, false);
}
}  // namespace detail

MeshLiftStats liftOnMesh(const MeshDrop& drop, const HeightMap& layout,
                         const std::vector<uint8_t>& sharp, std::vector<std::vector<Vec3d>>& passes,
                         double chordTol, Backend backend) {
  if (sharp.size() != size_t(layout.nx) * size_t(layout.ny))
    throw InputError("liftOnMesh: the sharp-cell mask has " + std::to_string(sharp.size()) +
                         " cells, the layout " + std::to_string(size_t(layout.nx) * layout.ny),
                     "planner");
  MeshLiftStats st;
  StepLaps lap(st.steps);
  // Which CL cells see a sharp cell under their cutter. A flagged feature lies within half a
  // spacing of a sharp cell's ray along the test's direction (s/√2 on a diagonal), the contact
  // within R of the CL point in plan, and a CL point within s/√2 of its cell's ray: a cell is near
  // when a sharp cell's ray lies within R/s + 1 + 1/√2 cells of it. That disc is ≈ 0.8 of the
  // square of side 2(R/s + 1) that a separable dilation would give.
  const int nx = layout.nx, ny = layout.ny;
  const double rc = drop.radius() / layout.spacing + 1.0 + std::sqrt(0.5) + 1e-9;
  const int reach = int(std::ceil(rc));
  // Per row, the distance in cells to the nearest sharp cell of that row, clamped to 65535
  // (beyond any reach: the test below compares it with at most rc).
  std::vector<uint16_t, NoInitAllocator<uint16_t>> rowDist(sharp.size());  // all written below
  parallelFor(
      ny,
      [&](int64_t j) {
        uint16_t* d = rowDist.data() + size_t(nx) * size_t(j);
        const uint8_t* m = sharp.data() + size_t(nx) * size_t(j);
        constexpr int kFar = 1 << 20;
        int last = -kFar;
        for (int i = 0; i < nx; ++i) {
          if (m[i]) last = i;
          d[i] = uint16_t(std::min(i - last, 65535));
        }
        last = 2 * kFar;
        for (int i = nx - 1; i >= 0; --i) {
          if (m[i]) last = i;
          d[i] = uint16_t(std::min<int>(d[i], std::min(last - i, 65535)));
        }
      },
      16);
  // Cell (i, j) is near when some row b within reach has h = rowDist(i, b) with
  // h² + (b − j)² ≤ rc², i.e. h ≤ lim[|b − j|], the largest such integer (−1: none). Row by row
  // against each row in reach, so the inner loop is a contiguous compare the compiler vectorizes
  // (a per-cell scan down the column was 30 ms of a 2-core plan).
  const double rc2 = rc * rc;
  std::vector<int> lim(size_t(reach) + 1);
  for (int d = 0; d <= reach; ++d) {
    const double r2 = rc2 - double(d) * d;
    int h = r2 < 0 ? -1 : int(std::floor(std::sqrt(r2)));
    while (double(h + 1) * (h + 1) + double(d) * d <= rc2) ++h;
    while (h >= 0 && double(h) * h + double(d) * d > rc2) --h;
    lim[size_t(d)] = h;
  }
  std::vector<uint8_t, NoInitAllocator<uint8_t>> near(sharp.size());  // every entry written below
  parallelFor(
      ny,
      [&](int64_t jj) {
        // Locals, not the captured references: a byte store may alias them, and a bound
        // reloaded on every iteration keeps the compiler from vectorizing.
        const int j = int(jj), n = nx;
        uint8_t* __restrict out = near.data() + size_t(n) * size_t(j);
        std::fill(out, out + n, uint8_t(0));
        for (int b = std::max(0, j - reach); b <= std::min(ny - 1, j + reach); ++b) {
          const int L = lim[size_t(std::abs(b - j))];
          if (L < 0) continue;
          const uint16_t Lu = uint16_t(L);
          const uint16_t* __restrict h = rowDist.data() + size_t(n) * size_t(b);
          for (int i = 0; i < n; ++i) out[i] |= uint8_t(h[i] <= Lu);
        }
      },
      8);
  lap("near cells");
  auto isNear = [&](const Vec3d& q) {
    const int i = int(std::lround((q.x() - layout.origin.x()) / layout.spacing));
    const int j = int(std::lround((q.y() - layout.origin.y()) / layout.spacing));
    return i < 0 || j < 0 || i >= nx || j >= ny || near[size_t(i) + size_t(nx) * j];
  };
  // The drops of the serial algorithm (per pass: re-drop the near points, then halve each
  // sagging chord depth first) in batches: the near points of all passes in one, then each
  // halving depth of all chords in one. A drop depends only on its point and bound, so the same
  // points get the same drops and the passes come out as the serial loop made them.
  const size_t np = passes.size();
  std::vector<size_t> first(np + 1, 0);  // per pass: its first checked point in the batch
  std::vector<std::vector<uint8_t>> flags(np);
  parallelFor(
      int64_t(np),
      [&](int64_t pi) {
        const std::vector<Vec3d>& pass = passes[size_t(pi)];
        std::vector<uint8_t>& flag = flags[size_t(pi)];
        flag.assign(pass.size(), 0);
        size_t c = 0;
        for (size_t k = 0; k < pass.size(); ++k) c += flag[k] = isNear(pass[k]);
        first[size_t(pi) + 1] = c;
      },
      16);
  for (size_t p = 0; p < np; ++p) first[p + 1] += first[p];
  const size_t nCheck = first[np];
  // Unconstructed (NoInitAllocator): every entry is written before it is read, and a serial
  // zero fill of ~18 MB cost more than the device's drops.
  std::vector<double, NoInitAllocator<double>> xy(2 * nCheck), lo(nCheck), z(nCheck);
  auto forPoints = [&](auto&& f) {  // f(pass, k, batch index) over the checked points
    parallelFor(
        int64_t(np),
        [&](int64_t pi) {
          size_t q = first[size_t(pi)];
          const std::vector<uint8_t>& flag = flags[size_t(pi)];
          for (size_t k = 0; k < flag.size(); ++k)
            if (flag[k]) f(passes[size_t(pi)], k, q++);
        },
        16);
  };
  forPoints([&](std::vector<Vec3d>& pass, size_t k, size_t q) {
    xy[2 * q] = pass[k].x(), xy[2 * q + 1] = pass[k].y();
    lo[q] = pass[k].z();
  });
  lap("flags and batch");
  const auto timedDrop = [&](size_t n) {
    const auto t0 = std::chrono::steady_clock::now();
    drop.dropMany(xy.data(), lo.data(), n, z.data(), backend);
    st.dropS += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++st.dropCalls;
  };
  timedDrop(nCheck);
  lap("drop checked points");
  st.checked = nCheck;
  {
    const size_t nb = (nCheck + 4095) / 4096;
    std::vector<size_t> lifted(nb, 0);
    std::vector<double> maxLift(nb, 0.0);
    parallelFor(int64_t(nb), [&](int64_t b) {
      for (size_t q = size_t(b) * 4096, q1 = std::min(nCheck, q + 4096); q < q1; ++q) {
        lifted[size_t(b)] += z[q] > lo[q] + 1e-6;
        maxLift[size_t(b)] = std::max(maxLift[size_t(b)], z[q] - lo[q]);
      }
    }, 4);
    for (size_t b = 0; b < nb; ++b) {
      st.lifted += lifted[b];
      st.maxLift = std::max(st.maxLift, maxLift[b]);
    }
  }
  forPoints([&](std::vector<Vec3d>& pass, size_t k, size_t q) { pass[k].z() = z[q]; });
  lap("lift statistics and write-back");

  // Chords to halve: one node per tried midpoint, the roots per pass in order of their chord.
  struct Chord {
    Vec3d a, b, mid;
    int depth = 0;
    bool kept = false;  // the midpoint sagged: inserted, and its halves tried when depth > 1
    int32_t left = -1, right = -1;
  };
  std::vector<size_t> firstRoot(np + 1, 0);
  std::vector<std::vector<size_t>> rootAt(np);  // per pass: chord k−1 → k of each root
  parallelFor(
      int64_t(np),
      [&](int64_t pi) {
        const std::vector<Vec3d>& pass = passes[size_t(pi)];
        const std::vector<uint8_t>& flag = flags[size_t(pi)];
        // Slope of the chord k−1 → k in its plan direction (0 when vertical).
        auto slope = [&](size_t k) {
          const double l = (pass[k].head<2>() - pass[k - 1].head<2>()).norm();
          return l > 0 ? (pass[k].z() - pass[k - 1].z()) / l : 0.0;
        };
        for (size_t k = 1; k < pass.size(); ++k) {
          if (!flag[k - 1] && !flag[k]) continue;
          // Only where the path bends down next to the chord can the chord sag into the part: a
          // bend of Δ in slope over the chord (length L) sags by about Δ·L/2 at a kink inside.
          const double L = (pass[k].head<2>() - pass[k - 1].head<2>()).norm();
          const double s = slope(k);
          const double bend = std::max(k >= 2 ? slope(k - 1) - s : kInf,
                                       k + 1 < pass.size() ? s - slope(k + 1) : kInf);
          if (bend * L > chordTol) rootAt[size_t(pi)].push_back(k);
        }
        firstRoot[size_t(pi) + 1] = rootAt[size_t(pi)].size();
      },
      16);
  for (size_t p = 0; p < np; ++p) firstRoot[p + 1] += firstRoot[p];
  std::vector<Chord> chords(firstRoot[np]);
  parallelFor(
      int64_t(np),
      [&](int64_t pi) {
        const std::vector<Vec3d>& pass = passes[size_t(pi)];
        for (size_t r = 0; r < rootAt[size_t(pi)].size(); ++r) {
          Chord& c = chords[firstRoot[size_t(pi)] + r];
          const size_t k = rootAt[size_t(pi)][r];
          c.a = pass[k - 1], c.b = pass[k], c.depth = 4;
        }
      },
      16);
  lap("chord roots");
  // Round by round: the midpoints of this depth's chords in one batch; a sagging one is kept and,
  // above depth 1, its two halves are the next round's chords.
  for (size_t begin = 0, end = chords.size(); begin < end; begin = end, end = chords.size()) {
    const size_t n = end - begin;
    xy.resize(2 * n), lo.resize(n), z.resize(n);
    parallelFor(
        int64_t(n),
        [&](int64_t q) {
          Chord& c = chords[begin + size_t(q)];
          const Vec3d m = 0.5 * (c.a + c.b);
          c.mid = m;
          xy[2 * q] = m.x(), xy[2 * q + 1] = m.y();
          lo[size_t(q)] = m.z() + chordTol;
        },
        4096);
    timedDrop(n);
    for (size_t q = 0; q < n; ++q) {
      Chord& c = chords[begin + q];
      if (z[q] <= c.mid.z() + chordTol) continue;
      c.kept = true;
      c.mid.z() = z[q];
      ++st.inserted;
      if (c.depth > 1) {
        const Vec3d a = c.a, b = c.b, mid = c.mid;
        const int depth = c.depth - 1;
        c.left = int32_t(chords.size());
        c.right = int32_t(chords.size() + 1);
        chords.push_back(Chord{a, mid, Vec3d::Zero(), depth});  // invalidates c
        chords.push_back(Chord{mid, b, Vec3d::Zero(), depth});
      }
    }
  }
  lap("chord rounds");
  // The passes with the kept midpoints in order (each chord: its left half, its midpoint, its
  // right half).
  parallelFor(
      int64_t(np),
      [&](int64_t pi) {
        std::vector<Vec3d>& pass = passes[size_t(pi)];
        const std::vector<size_t>& roots = rootAt[size_t(pi)];
        if (roots.empty()) return;
        std::vector<Vec3d> out;
        out.reserve(pass.size());
        auto emit = [&](auto&& self, int32_t c) -> void {
          const Chord& ch = chords[size_t(c)];
          if (!ch.kept) return;
          if (ch.left >= 0) self(self, ch.left);
          out.push_back(ch.mid);
          if (ch.right >= 0) self(self, ch.right);
        };
        size_t r = 0;
        for (size_t k = 0; k < pass.size(); ++k) {
          if (r < roots.size() && roots[r] == k) emit(emit, int32_t(firstRoot[size_t(pi)] + r++));
          out.push_back(pass[k]);
        }
        pass.swap(out);
      },
      4);
  lap("insert midpoints");
  return st;
}

#if !defined(VOXCAM_HAVE_CUDA)
// Without CUDA kernels there are no device tables (dropMany's Cuda is refused before this).
namespace detail {
struct MeshDropDevice::Impl {};
MeshDropDevice::MeshDropDevice(const MeshDropView&) {
  throw NotImplementedError("the exact mesh drop on CUDA: this build has no CUDA kernels");
}
MeshDropDevice::~MeshDropDevice() = default;
void MeshDropDevice::drop(const double*, const double*, size_t, double*) {
  throw NotImplementedError("the exact mesh drop on CUDA: this build has no CUDA kernels");
}
}  // namespace detail
#endif

}  // namespace voxcam::planner
