#include "simulator/stock.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdio>
#include <set>

#include "core/blank_spec.h"
#include "core/errors.h"
#include "core/memory.h"
#include "core/mesh.h"
#include "core/mesh_check.h"
#include "core/sdf_grid.h"
#include "core/mesh_query.h"

namespace voxcam::simulator {

using detail::kB;
using detail::kBV;
using detail::kTagInside;
using detail::kTagOutside;

namespace {

// Per allocated brick: the byte pool and the attribution pool.
constexpr size_t kBytesPerBrick = kBV * (sizeof(uint8_t) + sizeof(uint32_t));

std::string mm(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g mm", v);
  return b;
}

double defaultMargin(double voxel, double margin) {
  // Ramp (2 voxels each side at the default) plus two voxels, so the stock never touches the
  // grid boundary and its surface ramp is whole.
  return margin >= 0 ? margin : 4.0 * voxel;
}

// Exact SDF of an axis-aligned box.
double boxSdf(const Vec3d& p, const Aabb& b) {
  const Vec3d c = b.center(), h = 0.5 * b.size();
  const Vec3d q = (p - c).cwiseAbs() - h;
  return std::min(q.maxCoeff(), 0.0) + q.cwiseMax(0.0).norm();
}

}  // namespace

Vec3i StockSpec::brickDims() const {
  return Vec3i((dims.x() + kB - 1) / kB, (dims.y() + kB - 1) / kB, (dims.z() + kB - 1) / kB);
}

StockSpec StockSpec::covering(const Aabb& box, double v, double margin, double rampVoxels) {
  if (box.empty()) throw InputError("cannot cover an empty box with a stock grid");
  if (!(v > 0) || !std::isfinite(v)) throw UsageError("voxel size must be positive and finite");
  StockSpec s;
  s.voxel = v;
  s.rampVoxels = rampVoxels;
  s.origin = box.min.array() - margin;
  const Vec3d span = box.size().array() + 2.0 * margin;
  for (int a = 0; a < 3; ++a) {
    const double n = std::ceil(span[a] / v - 1e-9) + 1.0;
    if (!(n < double(INT_MAX / 2))) throw ResourceError("stock grid too large for voxel " + mm(v));
    s.dims[a] = int(std::max(1.0, n));
  }
  return s;
}

Stock::Stock(const StockSpec& spec, bool inside) : spec_(spec) {
  if (!(spec.voxel > 0)) throw UsageError("voxel size must be positive");
  bdims_ = spec.brickDims();
  const double nb = double(bdims_.x()) * bdims_.y() * bdims_.z();
  checkMemory(size_t(nb * sizeof(uint32_t)), "stock brick table");
  table_.assign(size_t(nb), inside ? kTagInside : kTagOutside);
}

size_t Stock::estimateBytes(const StockSpec& spec, double areaMm2) {
  const Vec3i bd = spec.brickDims();
  const double v = spec.voxel, s = kB * v, w = spec.rampHalfWidth();
  const double total = double(bd.x()) * bd.y() * bd.z();
  // Bricks a surface crosses (as SdfGrid::estimateBytes), doubled for the surface cutting adds.
  const double factor = 2.0 * w / s + 1.5 * (kB - 1) / double(kB);
  const double bricks = std::min(total, 2.0 * std::max(0.0, areaMm2) / (s * s) * factor);
  return size_t(total * sizeof(uint32_t)) + size_t(std::ceil(bricks)) * kBytesPerBrick;
}

void Stock::checkBudget(const Aabb& box, double voxel, double margin, double areaMm2,
                        const std::string& what) {
  const auto need = [&](double v) {
    return estimateBytes(StockSpec::covering(box, v, defaultMargin(v, margin)), areaMm2);
  };
  const size_t needed = need(voxel);
  if (needed <= memoryBudget()) return;
  // Bytes fall monotonically with the voxel: bisect for the finest that fits.
  double lo = voxel, hi = voxel * 2;
  while (need(hi) > memoryBudget() && hi < 1e6) hi *= 2;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (need(mid) > memoryBudget() ? lo : hi) = mid;
  }
  checkMemory(needed, what + " at voxel " + mm(voxel),
              "the finest voxel that fits is " + mm(std::ceil(hi * 1e4) / 1e4));
}

Stock Stock::fromSdf(const Aabb& bounds, double voxel, double surfaceArea,
                     const std::function<double(const Vec3d&)>& sdf, double margin) {
  margin = defaultMargin(voxel, margin);
  checkBudget(bounds, voxel, margin, surfaceArea, "stock");
  Stock s(StockSpec::covering(bounds, voxel, margin), false);
  s.materialBounds_ = bounds;
  const double w = s.spec_.rampHalfWidth();
  const double halfDiag = 0.5 * std::sqrt(3.0) * (kB - 1) * voxel;
  const Vec3i bd = s.bdims_;
  const int nb = bd.x() * bd.y() * bd.z();
  // Classify bricks by the SDF at their centre (Lipschitz-1), then fill the near ones.
  std::vector<uint8_t> near(size_t(nb), 0);
#pragma omp parallel for schedule(dynamic, 64)
  for (int b = 0; b < nb; ++b) {
    const int bi = b % bd.x(), bj = (b / bd.x()) % bd.y(), bk = b / (bd.x() * bd.y());
    const Vec3d c = s.spec_.origin + voxel * (Vec3d(bi, bj, bk) * kB + Vec3d::Constant(0.5 * (kB - 1)));
    const double d = sdf(c);
    if (d <= -(halfDiag + w)) {
      s.table_[size_t(b)] = kTagInside;
    } else if (d < halfDiag + w) {
      near[size_t(b)] = 1;
    }
  }
  std::vector<int> nearList;
  for (int b = 0; b < nb; ++b)
    if (near[size_t(b)]) nearList.push_back(b);
  // Room for the surface the cut adds (as the memory estimate assumes) without moving the pools.
  s.reservePool(2 * nearList.size() + 1024);
  for (int b : nearList) s.allocateBrick(b, 0);
  const Vec3i dims = s.spec_.dims;
#pragma omp parallel for schedule(dynamic, 4)
  for (int n = 0; n < int(nearList.size()); ++n) {
    const int b = nearList[size_t(n)];
    const int bi = b % bd.x(), bj = (b / bd.x()) % bd.y(), bk = b / (bd.x() * bd.y());
    uint8_t* vox = s.pool_.data() + size_t(s.table_[size_t(b)] - 2) * kBV;
    for (int lk = 0; lk < kB; ++lk)
      for (int lj = 0; lj < kB; ++lj)
        for (int li = 0; li < kB; ++li) {
          const int i = bi * kB + li, j = bj * kB + lj, k = bk * kB + lk;
          uint8_t v = 0;
          if (i < dims.x() && j < dims.y() && k < dims.z())
            v = detail::encodeCut(-sdf(s.spec_.origin + voxel * Vec3d(i, j, k)), w);
          vox[li + kB * (lj + kB * lk)] = v;
        }
  }
  s.compact();
  return s;
}

Stock Stock::box(const Aabb& b, double voxel, double margin) {
  if (b.empty() || (b.size().array() <= 0).any()) throw InputError("stock box is empty");
  const Vec3d e = b.size();
  const double area = 2 * (e.x() * e.y() + e.y() * e.z() + e.x() * e.z());
  return fromSdf(b, voxel, area, [b](const Vec3d& p) { return boxSdf(p, b); }, margin);
}

Stock Stock::cylinderX(double x0, double x1, double radius, double voxel, double margin) {
  if (!(x1 > x0) || !(radius > 0)) throw InputError("stock cylinder is empty");
  Aabb b;
  b.extend(Vec3d(x0, -radius, -radius));
  b.extend(Vec3d(x1, radius, radius));
  const double area = 2 * kPi * radius * (x1 - x0) + 2 * kPi * radius * radius;
  const double xc = 0.5 * (x0 + x1), hx = 0.5 * (x1 - x0);
  Stock s = fromSdf(
      b, voxel, area,
      [=](const Vec3d& p) {
        const double dr = std::hypot(p.y(), p.z()) - radius, dx = std::abs(p.x() - xc) - hx;
        return std::min(std::max(dr, dx), 0.0) + std::hypot(std::max(dr, 0.0), std::max(dx, 0.0));
      },
      margin);
  s.materialRadius_ = radius;
  return s;
}

double Stock::materialRadius() const { return materialRadius(0); }

double Stock::materialRadius(uint32_t axis) const {
  if (axis == 0 && materialRadius_ >= 0) return materialRadius_;
  const Aabb& b = materialBounds_;
  if (b.empty()) return 1e30;
  const int u = axis == 0 ? 1 : 0;  // the coordinates across the axis: (y, z) or (x, z)
  double r = 0;
  for (int c = 0; c < 4; ++c)
    r = std::max(r, std::hypot((c & 1) ? b.max[u] : b.min[u], (c & 2) ? b.max.z() : b.min.z()));
  return r;
}

Stock Stock::fromMesh(const Mesh& mesh, double voxel, double margin) {
  if (mesh.size() == 0) throw InputError("mesh blank has no triangles");
  // The exact CGAL distance per near-surface voxel (a faster voxelizer, core/voxelize.h, is the
  // planner's; this path keeps the simulator's blank exact to the mesh).
  const MeshQuery query(mesh);
  return fromSdf(mesh.bounds(), voxel, mesh.area(),
                 [&query](const Vec3d& p) { return query.signedDistance(p); }, margin);
}

Stock Stock::fromBlank(const std::string& blank, double voxel) {
  const BlankSpec spec = BlankSpec::parse(blank);
  switch (spec.kind) {
    case BlankSpec::Box:
      return box(spec.box, voxel);
    case BlankSpec::Cylinder:
      return cylinderX(spec.x0, spec.x1, spec.radius, voxel);
    case BlankSpec::Mesh:
      break;
  }
  const Mesh m = loadMesh(spec.meshPath);
  // An open blank has no inside: its signed distance would be garbage near the holes.
  MeshCheckOptions mo;
  mo.selfIntersections = false;
  const MeshReport rep = checkMesh(m, mo);
  if (!rep.closed())
    throw InputError("mesh blank is not closed: " + std::to_string(rep.boundaryEdges) +
                         " open (boundary) edges, " + std::to_string(rep.nonManifoldEdges) +
                         " non-manifold edges; a blank must be a watertight solid",
                     spec.meshPath);
  if (!(m.volume() > 0))
    throw InputError("mesh blank is not a closed outward-oriented solid", spec.meshPath);
  return fromMesh(m, voxel);
}

uint32_t Stock::allocateBrick(int b, uint8_t fill) {
  uint32_t slot;
  if (!free_.empty()) {
    slot = free_.back();
    free_.pop_back();
  } else {
    slot = uint32_t(pool_.size() / kBV);
    pool_.resize(pool_.size() + kBV);
    moves_.resize(moves_.size() + kBV);
  }
  std::fill_n(pool_.begin() + size_t(slot) * kBV, kBV, fill);
  std::fill_n(moves_.begin() + size_t(slot) * kBV, kBV, kNoMove);
  table_[size_t(b)] = slot + 2;
  ++allocated_;
  return slot;
}

void Stock::reservePool(size_t bricks) {
  pool_.reserve(bricks * kBV);
  moves_.reserve(bricks * kBV);
}

void Stock::freeBrick(int b, uint32_t tag) {
  const uint32_t t = table_[size_t(b)];
  if (t < 2) return;
  free_.push_back(t - 2);
  table_[size_t(b)] = tag;
  --allocated_;
}

void Stock::rebuildFreeList() {
  const size_t slots = pool_.size() / kBV;
  std::vector<uint8_t> used(slots, 0);
  allocated_ = 0;
  for (uint32_t t : table_)
    if (t >= 2) {
      used[t - 2] = 1;
      ++allocated_;
    }
  free_.clear();
  for (size_t s = slots; s-- > 0;)
    if (!used[s]) free_.push_back(uint32_t(s));
}

size_t Stock::compact() {
  // Classify the allocated bricks in parallel (0 keep, 1 all outside, 2 all inside and never cut),
  // then free them in table order, so the free list is the same for any thread count.
  std::vector<uint8_t> verdict(table_.size(), 0);
#pragma omp parallel for schedule(dynamic, 1024)
  for (int64_t bb = 0; bb < int64_t(table_.size()); ++bb) {
    const size_t b = size_t(bb);
    const uint32_t t = table_[b];
    if (t < 2) continue;
    const uint8_t* v = pool_.data() + size_t(t - 2) * kBV;
    const uint32_t* m = moves_.data() + size_t(t - 2) * kBV;
    // Voxels beyond the grid's edge are padding and do not keep a brick alive.
    const int bi = int(b % bdims_.x()), bj = int((b / bdims_.x()) % bdims_.y()),
              bk = int(b / (size_t(bdims_.x()) * bdims_.y()));
    bool all0 = true, all255 = true, cut = false;
    for (int lk = 0; lk < kB && (all0 || all255); ++lk)
      for (int lj = 0; lj < kB; ++lj)
        for (int li = 0; li < kB; ++li) {
          if (bi * kB + li >= spec_.dims.x() || bj * kB + lj >= spec_.dims.y() ||
              bk * kB + lk >= spec_.dims.z())
            continue;
          const int idx = li + kB * (lj + kB * lk);
          all0 = all0 && v[idx] == 0;
          all255 = all255 && v[idx] == 255;
          cut = cut || m[idx] != kNoMove;
        }
    verdict[b] = all0 ? 1 : (all255 && !cut) ? 2 : 0;
  }
  size_t freed = 0;
  for (size_t b = 0; b < table_.size(); ++b) {
    if (!verdict[b]) continue;
    freeBrick(int(b), verdict[b] == 1 ? kTagOutside : kTagInside);
    ++freed;
  }
  return freed;
}

uint8_t Stock::get(int i, int j, int k) const { return view().get(i, j, k); }

uint32_t Stock::moveAt(int i, int j, int k) const {
  const Vec3i& d = spec_.dims;
  if (i < 0 || j < 0 || k < 0 || i >= d.x() || j >= d.y() || k >= d.z()) return kNoMove;
  const uint32_t t = table_[size_t(brickIndex(i / kB, j / kB, k / kB))];
  if (t < 2) return kNoMove;
  return moves_[size_t(t - 2) * kBV + (i % kB) + kB * ((j % kB) + kB * (k % kB))];
}

void Stock::set(int i, int j, int k, uint8_t v) {
  const Vec3i& d = spec_.dims;
  if (i < 0 || j < 0 || k < 0 || i >= d.x() || j >= d.y() || k >= d.z())
    throw InternalError("Stock::set outside the grid");
  const int b = brickIndex(i / kB, j / kB, k / kB);
  uint32_t t = table_[size_t(b)];
  if (t < 2) {
    if ((t == kTagInside && v == 255) || (t == kTagOutside && v == 0)) return;
    allocateBrick(b, t == kTagInside ? 255 : 0);
    t = table_[size_t(b)];
  }
  pool_[size_t(t - 2) * kBV + (i % kB) + kB * ((j % kB) + kB * (k % kB))] = v;
}

float Stock::sample(const Vec3d& p) const { return view().sample(p.x(), p.y(), p.z()); }

double Stock::distance(const Vec3d& p) const {
  const double w = spec_.rampHalfWidth();
  return (128.0 - double(sample(p))) * w / 128.0;
}

std::optional<double> Stock::raycast(const Vec3d& o, const Vec3d& dir, double tMax,
                                     double tol) const {
  const SdfGridView g = view();
  const double step = 0.5 * spec_.voxel;
  auto f = [&](double t) {
    const Vec3d p = o + t * dir;
    return double(g.sample(p.x(), p.y(), p.z())) - 128.0;
  };
  double t0 = 0, f0 = f(0);
  if (f0 > 0) return 0.0;
  while (t0 < tMax) {
    const double t1 = std::min(tMax, t0 + step), f1 = f(t1);
    if (f1 > 0) {
      double a = t0, b = t1, fa = f0;
      while (b - a > tol) {
        const double m = 0.5 * (a + b), fm = f(m);
        if ((fm > 0) == (fa > 0)) {
          a = m;
          fa = fm;
        } else {
          b = m;
        }
      }
      // Linear interpolation within the final bracket (the field is trilinear along the ray).
      const double fb = f(b);
      return fb != fa ? a + (b - a) * (0 - fa) / (fb - fa) : 0.5 * (a + b);
    }
    t0 = t1;
    f0 = f1;
  }
  return std::nullopt;
}

double Stock::insideVolume() const {
  const double v = spec_.voxel, v3 = v * v * v;
  const double w = spec_.rampHalfWidth();
  const Vec3i d = spec_.dims;
  double total = 0;
  for (size_t b = 0; b < table_.size(); ++b) {
    const uint32_t t = table_[b];
    if (t == kTagOutside) continue;
    const int bi = int(b % bdims_.x()), bj = int((b / bdims_.x()) % bdims_.y()),
              bk = int(b / (size_t(bdims_.x()) * bdims_.y()));
    const int ni = std::min(kB, d.x() - bi * kB), nj = std::min(kB, d.y() - bj * kB),
              nk = std::min(kB, d.z() - bk * kB);
    if (t == kTagInside) {
      total += double(ni) * nj * nk * v3;
      continue;
    }
    const uint8_t* vox = pool_.data() + size_t(t - 2) * kBV;
    double sum = 0;
    for (int lk = 0; lk < nk; ++lk)
      for (int lj = 0; lj < nj; ++lj)
        for (int li = 0; li < ni; ++li) {
          const double sd = (128.0 - vox[li + kB * (lj + kB * lk)]) * w / 128.0;
          sum += std::clamp(0.5 - sd / v, 0.0, 1.0);
        }
    total += sum * v3;
  }
  return total;
}

std::vector<uint32_t> Stock::movesNear(const Vec3d& p, double radius) const {
  std::set<uint32_t> found;
  const double v = spec_.voxel;
  const Vec3d g0 = (p - spec_.origin) / v;
  const int r = int(std::ceil(radius / v));
  const int ci = int(std::lround(g0.x())), cj = int(std::lround(g0.y())),
            ck = int(std::lround(g0.z()));
  for (int k = ck - r; k <= ck + r; ++k)
    for (int j = cj - r; j <= cj + r; ++j)
      for (int i = ci - r; i <= ci + r; ++i) {
        const Vec3d q = spec_.origin + v * Vec3d(i, j, k);
        if ((q - p).squaredNorm() > radius * radius) continue;
        const uint32_t m = moveAt(i, j, k);
        if (m != kNoMove) found.insert(m);
      }
  return {found.begin(), found.end()};
}

size_t Stock::memoryBytes() const {
  return table_.size() * sizeof(uint32_t) + pool_.size() + moves_.size() * sizeof(uint32_t);
}

SdfGridView Stock::view() const {
  GridSpec gs;
  gs.origin = spec_.origin;
  gs.voxel = spec_.voxel;
  gs.dims = spec_.dims;
  gs.rampVoxels = spec_.rampVoxels;
  return SdfGrid::makeView(gs, bdims_, table_.data(), pool_.data());
}

detail::StockView Stock::mutableView() {
  const SdfGridView v = view();
  detail::StockView g;
  g.table = table_.data();
  g.pool = pool_.data();
  g.moves = moves_.data();
  g.nx = v.nx;
  g.ny = v.ny;
  g.nz = v.nz;
  g.bx = v.bx;
  g.by = v.by;
  g.bz = v.bz;
  g.ox = v.ox;
  g.oy = v.oy;
  g.oz = v.oz;
  g.voxel = v.voxel;
  g.w = spec_.rampHalfWidth();
  return g;
}

}  // namespace voxcam::simulator
