#include "core/sdf_grid.h"

#include <atomic>
#include <climits>
#include <cmath>
#include <cstdio>
#include <exception>
#include <mutex>
#include <string>

#include "core/errors.h"
#include "core/memory.h"
#include "core/parallel.h"

namespace voxcam {

namespace {

constexpr int kB = SdfGrid::kBrick;
constexpr int kBV = kB * kB * kB;
// Transient table mark used by fromSdf for a brick near the surface whose contents are not known.
constexpr uint32_t kNearMark = 0xFFFFFFFFu;
// fromSdf classifies bricks through super-bricks of kSuper³ bricks first, so a large grid costs
// one SDF call per kSuper³ bricks away from the surface instead of one per brick.
constexpr int kSuper = 4;

int64_t ceilDiv(int64_t a, int64_t b) { return (a + b - 1) / b; }

std::string dimsText(const Vec3i& d) {
  return std::to_string(d.x()) + "x" + std::to_string(d.y()) + "x" + std::to_string(d.z());
}

std::string formatMm(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3g mm", v);
  return buf;
}

// Brick counts per axis of a valid spec; throws InputError otherwise. The view indexes bricks with
// an int, so the table must have at most INT_MAX entries (that is also far beyond any budget).
Vec3i validatedBrickDims(const GridSpec& s) {
  if (!(s.voxel > 0) || !std::isfinite(s.voxel))
    throw InputError("voxel size must be positive and finite, got " + std::to_string(s.voxel));
  if (!s.origin.allFinite()) throw InputError("grid origin must be finite");
  if (!(s.rampVoxels > 0) || !std::isfinite(s.rampVoxels))
    throw InputError("surface ramp width must be positive, got " + std::to_string(s.rampVoxels) +
                     " voxels");
  if ((s.dims.array() <= 0).any())
    throw InputError("grid dimensions must be positive, got " + dimsText(s.dims));
  if ((s.dims.array() > INT_MAX - 2 * kB).any())
    throw InputError("grid dimensions " + dimsText(s.dims) + " are too large");
  const Vec3i bd(int(ceilDiv(s.dims.x(), kB)), int(ceilDiv(s.dims.y(), kB)),
                 int(ceilDiv(s.dims.z(), kB)));
  const double bricks = double(bd.x()) * double(bd.y()) * double(bd.z());
  if (bricks > double(INT_MAX))
    throw InputError("grid " + dimsText(s.dims) + " has " + std::to_string(int64_t(bricks)) +
                     " bricks, more than the brick table can index (2^31); use a larger voxel");
  return bd;
}

size_t tableBytes(const Vec3i& bd) {
  return size_t(bd.x()) * size_t(bd.y()) * size_t(bd.z()) * sizeof(uint32_t);
}

// "the largest voxel that fits is ..." for a grid whose table scales with 1/v³ and pool with 1/v².
std::string largestVoxelHint(double voxel, double table, double pool) {
  const double budget = double(memoryBudget());
  auto need = [&](double r) { return table * r * r * r + pool * r * r; };  // r = voxel / voxel'
  if (need(1.0) <= budget) return {};
  double lo = 0, hi = 1;  // need(lo) fits, need(hi) does not
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (need(mid) <= budget ? lo : hi) = mid;
  }
  if (lo <= 0) return {};
  return "the largest voxel that fits is about " + formatMm(voxel / lo * 1.001);
}

// Runs f(i) for i in [0, n) on threads; the first exception thrown by f is rethrown here
// (an exception must not leave an OpenMP region), the remaining work is skipped.
template <typename F>
void parallelForChecked(int64_t n, F&& f, int64_t grain = 64) {
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex m;
  parallelFor(
      n,
      [&](int64_t i) {
        if (failed.load(std::memory_order_relaxed)) return;
        try {
          f(i);
        } catch (...) {
          std::lock_guard<std::mutex> lock(m);
          if (!error) error = std::current_exception();
          failed = true;
        }
      },
      grain);
  if (error) std::rethrow_exception(error);
}

}  // namespace

GridSpec GridSpec::covering(const Aabb& box, double v, double margin, double rampVoxels) {
  if (box.empty()) throw InputError("cannot cover an empty box with a grid");
  if (!(v > 0) || !std::isfinite(v)) throw InputError("voxel size must be positive and finite");
  if (!(margin >= 0) || !std::isfinite(margin)) throw InputError("grid margin must be >= 0");
  GridSpec s;
  s.voxel = v;
  s.rampVoxels = rampVoxels;
  const Vec3d span = box.size().array() + 2.0 * margin;
  for (int a = 0; a < 3; ++a) {
    const double n = std::ceil(span[a] / v - 1e-9) + 1.0;
    if (!(n < double(INT_MAX))) throw InputError("grid too large for voxel " + formatMm(v));
    s.dims[a] = int(std::max(1.0, n));
  }
  // Centred on the box, so the margin is the same on both sides.
  s.origin = box.center() - 0.5 * v * (s.dims.cast<double>().array() - 1.0).matrix();
  return s;
}

Aabb GridSpec::bounds() const {
  Aabb b;
  if ((dims.array() <= 0).any()) return b;
  b.min = origin;
  b.max = origin + voxel * (dims.cast<double>().array() - 1.0).matrix();
  return b;
}

SdfGrid::SdfGrid(const GridSpec& spec, bool inside) : spec_(spec) {
  brickDims_ = validatedBrickDims(spec);
  const size_t tb = tableBytes(brickDims_);
  checkMemory(tb, "the brick table of a " + dimsText(spec.dims) + " voxel grid",
              largestVoxelHint(spec.voxel, double(tb), 0));
  table_.assign(tb / sizeof(uint32_t), inside ? kInside : kOutside);
}

SdfGrid SdfGrid::fromSdf(const GridSpec& spec, const std::function<double(const Vec3d&)>& sdf) {
  SdfGrid g(spec, false);  // validates, checks and allocates the table
  const Vec3i bd = g.brickDims_;
  const double v = spec.voxel, w = spec.rampHalfWidth();
  const Vec3i& n = spec.dims;

  // 1. Classify by the SDF at super-brick, then brick centres: a region whose centre is farther
  //    from the surface than its half-diagonal (over voxel centres) + w holds only saturated voxels
  //    (Lipschitz 1), so it is uniform with the centre's sign. Each task writes its own bricks.
  const Vec3i sd((bd.x() + kSuper - 1) / kSuper, (bd.y() + kSuper - 1) / kSuper,
                 (bd.z() + kSuper - 1) / kSuper);
  const double hdSuper = std::sqrt(3.0) * 0.5 * (kSuper * kB - 1) * v;
  const double hdBrick = std::sqrt(3.0) * 0.5 * (kB - 1) * v;
  auto brickIndex = [&](int64_t i, int64_t j, int64_t k) { return i + bd.x() * (j + bd.y() * k); };
  parallelForChecked(
      int64_t(sd.x()) * sd.y() * sd.z(),
      [&](int64_t s) {
        const int si = int(s % sd.x()), sj = int((s / sd.x()) % sd.y()),
                  sk = int(s / (int64_t(sd.x()) * sd.y()));
        const Vec3d c =
            spec.worldOf(Vec3d(kSuper * kB * si, kSuper * kB * sj, kSuper * kB * sk).array() +
                         0.5 * (kSuper * kB - 1));
        const double dc = sdf(c);
        const int i1 = std::min(bd.x(), (si + 1) * kSuper),
                  j1 = std::min(bd.y(), (sj + 1) * kSuper),
                  k1 = std::min(bd.z(), (sk + 1) * kSuper);
        for (int bk = sk * kSuper; bk < k1; ++bk)
          for (int bj = sj * kSuper; bj < j1; ++bj)
            for (int bi = si * kSuper; bi < i1; ++bi) {
              uint32_t tag;
              if (std::abs(dc) > hdSuper + w) {
                tag = dc < 0 ? kInside : kOutside;
              } else {
                const Vec3d cb =
                    spec.worldOf(Vec3d(kB * bi, kB * bj, kB * bk).array() + 0.5 * (kB - 1));
                const double d =
                    sdf(cb);  // NaN compares false: the brick is evaluated voxel by voxel
                tag = std::abs(d) > hdBrick + w ? (d < 0 ? kInside : kOutside) : kNearMark;
              }
              g.table_[size_t(brickIndex(bi, bj, bk))] = tag;
            }
      },
      1);

  std::vector<int32_t> near;
  for (size_t b = 0; b < g.table_.size(); ++b)
    if (g.table_[b] == kNearMark) near.push_back(int32_t(b));

  // Voxel ranges of brick b (partial at the far grid faces).
  auto brickBox = [&](int32_t b, Vec3i& lo, Vec3i& cnt) {
    const int bi = b % bd.x(), bj = (b / bd.x()) % bd.y(), bk = b / (bd.x() * bd.y());
    lo = Vec3i(kB * bi, kB * bj, kB * bk);
    cnt = Vec3i(std::min(kB, n.x() - lo.x()), std::min(kB, n.y() - lo.y()),
                std::min(kB, n.z() - lo.z()));
  };

  // 2. Near bricks: which of them really hold a ramp voxel (early exit on the first one that
  //    differs), so the pool is sized exactly and checked before it is allocated.
  std::vector<uint8_t> mixed(near.size(), 0);
  parallelForChecked(int64_t(near.size()), [&](int64_t t) {
    Vec3i lo, cnt;
    brickBox(near[size_t(t)], lo, cnt);
    int first = -1;
    for (int k = 0; k < cnt.z(); ++k)
      for (int j = 0; j < cnt.y(); ++j)
        for (int i = 0; i < cnt.x(); ++i) {
          const int e = encode(sdf(spec.worldOf(Vec3d(lo.x() + i, lo.y() + j, lo.z() + k))), w);
          if (first < 0) first = e;
          if (e != first || (e != 0 && e != 255)) {
            mixed[size_t(t)] = 1;
            return;
          }
        }
    g.table_[size_t(near[size_t(t)])] = first == 255 ? kInside : kOutside;
  });

  size_t nMixed = 0;
  for (uint8_t m : mixed) nMixed += m;
  const size_t tb = g.table_.size() * sizeof(uint32_t);
  const size_t pb = nMixed * size_t(kBV);
  checkMemory(tb + pb, "a " + dimsText(spec.dims) + " voxel grid at " + formatMm(v),
              largestVoxelHint(v, double(tb), double(pb)));

  // 3. Pool indices in brick order (deterministic), then fill in parallel.
  std::vector<int32_t> mixedBricks;
  mixedBricks.reserve(nMixed);
  for (size_t t = 0; t < near.size(); ++t)
    if (mixed[t]) {
      g.table_[size_t(near[t])] = uint32_t(mixedBricks.size() + 2);
      mixedBricks.push_back(near[t]);
    }
  std::vector<int32_t>().swap(near);
  g.pool_.assign(pb, 0);
  parallelForChecked(int64_t(mixedBricks.size()), [&](int64_t t) {
    Vec3i lo, cnt;
    brickBox(mixedBricks[size_t(t)], lo, cnt);
    uint8_t* dst = g.pool_.data() + size_t(t) * kBV;
    for (int k = 0; k < cnt.z(); ++k)
      for (int j = 0; j < cnt.y(); ++j)
        for (int i = 0; i < cnt.x(); ++i)
          dst[i + kB * (j + kB * k)] =
              encode(sdf(spec.worldOf(Vec3d(lo.x() + i, lo.y() + j, lo.z() + k))), w);
  });
  return g;
}

SdfGrid SdfGrid::fromLayout(const GridSpec& spec, std::vector<uint32_t> table, BrickPool pool) {
  SdfGrid g;
  g.spec_ = spec;
  g.brickDims_ = validatedBrickDims(spec);
  const size_t tb = tableBytes(g.brickDims_);
  if (table.size() * sizeof(uint32_t) != tb || pool.size() % size_t(kBV) != 0)
    throw InputError("brick layout does not match a " + dimsText(spec.dims) + " voxel grid");
  const size_t nAlloc = pool.size() / kBV;
  for (uint32_t t : table)
    if (t >= 2 && size_t(t - 2) >= nAlloc)
      throw InputError("brick layout names a pool brick it does not hold");
  checkMemory(tb + pool.size(),
              "a " + dimsText(spec.dims) + " voxel grid at " + formatMm(spec.voxel),
              largestVoxelHint(spec.voxel, double(tb), double(pool.size())));
  g.table_ = std::move(table);
  g.pool_ = std::move(pool);
  return g;
}

SdfGrid SdfGrid::onDeviceOnly(const GridSpec& spec, std::shared_ptr<const SdfGridDeviceCopy> copy) {
  SdfGrid g;
  g.spec_ = spec;
  g.brickDims_ = validatedBrickDims(spec);
  if (!copy || copy->tableEntries * sizeof(uint32_t) != tableBytes(g.brickDims_) ||
      copy->poolBytes % size_t(kBV) != 0)
    throw InternalError("device copy of a voxel grid does not match a " + dimsText(spec.dims) +
                        " voxel grid");
  g.device_ = std::move(copy);
  g.deviceOnly_ = true;
  return g;
}

void SdfGrid::throwDeviceOnly() {
  throw InternalError(
      "this voxel grid's bytes are in GPU memory only (voxelized with hostCopy = false); the "
      "host cannot read them");
}

SdfGridView SdfGrid::deviceView() const {
  if (!device_) throw InternalError("voxel grid has no device copy");
  return makeView(spec_, brickDims_, device_->table, device_->pool);
}

size_t SdfGrid::allocatedBricks() const {
  return (deviceOnly_ ? device_->poolBytes : pool_.size()) / kBrickVoxels;
}

uint8_t SdfGrid::get(int i, int j, int k) const { return view().get(i, j, k); }

void SdfGrid::attachDeviceCopy(std::shared_ptr<const SdfGridDeviceCopy> copy) {
  if (copy && (copy->tableEntries != table_.size() || copy->poolBytes != pool_.size()))
    throw InternalError("device copy of a voxel grid does not match its layout");
  device_ = std::move(copy);
}

void SdfGrid::set(int i, int j, int k, uint8_t v) {
  requireHostBytes();
  device_.reset();  // the bytes may change
  const Vec3i& n = spec_.dims;
  if (i < 0 || j < 0 || k < 0 || i >= n.x() || j >= n.y() || k >= n.z()) return;
  const size_t b = size_t(i / kB) + size_t(brickDims_.x()) *
                                        (size_t(j / kB) + size_t(brickDims_.y()) * size_t(k / kB));
  uint32_t t = table_[b];
  if (t < 2) {
    const uint8_t u = t == kInside ? 255 : 0;
    if (v == u) return;
    const size_t idx = pool_.size() / kBV;
    if (idx + 2 > size_t(UINT32_MAX)) throw ResourceError("the brick pool is full");
    pool_.resize(pool_.size() + kBV, u);
    t = uint32_t(idx + 2);
    table_[b] = t;
  }
  pool_[size_t(t - 2) * kBV + size_t(i % kB + kB * (j % kB + kB * (k % kB)))] = v;
}

uint8_t SdfGrid::encode(double d, double w) {
  const double x = 128.0 - 128.0 * d / w;
  if (!(x > 0.0)) return 0;  // also NaN: no material where the distance is unknown
  if (x >= 255.0) return 255;
  return uint8_t(std::lround(x));
}

double SdfGrid::decode(uint8_t v, double w) { return (128.0 - double(v)) * w / 128.0; }

float SdfGrid::sample(const Vec3d& p) const { return view().sample(p.x(), p.y(), p.z()); }

double SdfGrid::distance(const Vec3d& p) const {
  const double w = spec_.rampHalfWidth();
  return std::clamp((128.0 - double(sample(p))) * w / 128.0, -w, w);
}

Vec3d SdfGrid::gradient(const Vec3d& p) const {
  Vec3d g;
  view().gradient(p.x(), p.y(), p.z(), g.x(), g.y(), g.z());
  return g;
}

std::optional<double> SdfGrid::raycast(const Vec3d& o, const Vec3d& dir, double tMax,
                                       double tol) const {
  requireHostBytes();
  if (table_.empty() || !(tMax >= 0) || !o.allFinite() || !dir.allFinite()) return std::nullopt;
  const double len = dir.norm();
  if (!(len > 0)) return std::nullopt;
  if (!(tol > 0)) tol = 1e-4;
  const SdfGridView g = view();
  const Vec3d a = spec_.gridOf(o), b = dir / spec_.voxel;  // grid coordinates a + t·b
  auto f = [&](double t) {
    const Vec3d p = o + t * dir;
    return double(g.sample(p.x(), p.y(), p.z())) - 128.0;
  };

  // Outside the closed box [-1, n] of grid coordinates every sample is 0 (f = -128): clip to it.
  double tIn = 0, tOut = tMax;
  for (int ax = 0; ax < 3; ++ax) {
    const double lo = -1.0, hi = spec_.dims[ax];
    if (b[ax] == 0) {
      if (a[ax] <= lo || a[ax] >= hi) return std::nullopt;
      continue;
    }
    double t0 = (lo - a[ax]) / b[ax], t1 = (hi - a[ax]) / b[ax];
    if (t0 > t1) std::swap(t0, t1);
    tIn = std::max(tIn, t0);
    tOut = std::min(tOut, t1);
  }
  if (tIn > tOut) return std::nullopt;
  // f(0) = -128 whenever o lies outside the box, so starting at tIn changes no sign.
  const double f0 = tIn > 0 ? -128.0 : f(0.0);
  if (f0 == 0) return 0.0;
  const double step = 0.5 * spec_.voxel / len;

  // Exit parameter of the region where the trilinear stencil lies inside one uniform brick (the
  // value is constant there), or -1 when the point at t is not in such a region.
  auto uniformExit = [&](double t) {
    const Vec3d q = a + t * b;
    double tx = kInf;
    for (int ax = 0; ax < 3; ++ax) {
      const double fl = std::floor(q[ax]);
      if (fl < 0 || fl + 1 >= spec_.dims[ax]) return -1.0;
      const double base = kB * std::floor(fl / kB);
      if (fl + 1 > base + kB - 1) return -1.0;
      const double hi = std::min(base + kB - 1, double(spec_.dims[ax] - 1));
      if (b[ax] > 0)
        tx = std::min(tx, t + (hi - q[ax]) / b[ax]);
      else if (b[ax] < 0)
        tx = std::min(tx, t + (base - q[ax]) / b[ax]);
    }
    const int64_t bi = int64_t(q.x()) / kB, bj = int64_t(q.y()) / kB, bk = int64_t(q.z()) / kB;
    const uint32_t tag = table_[size_t(bi + brickDims_.x() * (bj + brickDims_.y() * bk))];
    return tag < 2 ? tx : -1.0;
  };

  double t0 = tIn, fa = f0;
  while (t0 < tOut) {
    double t1 = t0 + step;
    const double ex = uniformExit(t0);
    if (ex > t1) t1 = ex;  // skip the constant region in one go
    t1 = std::min(t1, tOut);
    const double fb = f(t1);
    if (fb == 0) return t1;
    if ((fa < 0) != (fb < 0)) {
      double lo = t0, hi = t1, flo = fa;
      while (hi - lo > tol) {
        const double mid = 0.5 * (lo + hi), fm = f(mid);
        if (fm == 0) return mid;
        if ((fm < 0) == (flo < 0)) {
          lo = mid;
          flo = fm;
        } else {
          hi = mid;
        }
      }
      // Secant on the last bracket: stays inside it, so the tolerance holds, and is usually far
      // closer to the crossing than the midpoint.
      const double fhi = f(hi);
      const double den = flo - fhi;
      return den != 0 ? lo + (hi - lo) * flo / den : 0.5 * (lo + hi);
    }
    t0 = t1;
    fa = fb;
  }
  return std::nullopt;
}

size_t SdfGrid::compact() {
  requireHostBytes();
  device_.reset();
  const size_t nAlloc = pool_.size() / kBV;
  if (nAlloc == 0) return 0;
  std::vector<int64_t> owner(nAlloc, -1);
  for (size_t b = 0; b < table_.size(); ++b)
    if (table_[b] >= 2) owner[table_[b] - 2] = int64_t(b);
  const Vec3i& n = spec_.dims;
  size_t kept = 0, freed = 0;
  for (size_t p = 0; p < nAlloc; ++p) {
    const int64_t b = owner[p];
    if (b < 0) continue;  // cannot happen: every pool brick has its table entry
    const uint8_t* src = pool_.data() + p * kBV;
    // Only voxels inside the grid count: padding of the bricks at the far faces is never read.
    const int bi = int(b % brickDims_.x()), bj = int((b / brickDims_.x()) % brickDims_.y()),
              bk = int(b / (int64_t(brickDims_.x()) * brickDims_.y()));
    const int cx = std::min(kB, n.x() - kB * bi), cy = std::min(kB, n.y() - kB * bj),
              cz = std::min(kB, n.z() - kB * bk);
    const uint8_t first = src[0];
    bool uniform = first == 0 || first == 255;
    for (int k = 0; k < cz && uniform; ++k)
      for (int j = 0; j < cy && uniform; ++j)
        for (int i = 0; i < cx; ++i)
          if (src[i + kB * (j + kB * k)] != first) {
            uniform = false;
            break;
          }
    if (uniform) {
      table_[size_t(b)] = first == 255 ? kInside : kOutside;
      ++freed;
    } else {
      if (kept != p) std::copy(src, src + kBV, pool_.data() + kept * kBV);
      table_[size_t(b)] = uint32_t(kept + 2);
      ++kept;
    }
  }
  pool_.resize(kept * kBV);
  if (freed > 0) pool_.shrink_to_fit();
  return freed;
}

size_t SdfGrid::memoryBytes() const {
  return table_.capacity() * sizeof(uint32_t) + pool_.capacity();
}

size_t SdfGrid::estimateBytes(const GridSpec& spec, double surfaceAreaMm2) {
  const Vec3i bd = validatedBrickDims(spec);
  const double v = spec.voxel, s = kB * v, w = spec.rampHalfWidth();
  // Bricks holding a ramp voxel: those whose voxel-centre box (edge (kB-1)·v) meets the band
  // |d| < w. Per unit area of a plane with normal n that is (2w + (kB-1)·v·|n|₁) / s³ bricks;
  // |n|₁ averages 1.5 over all orientations (1 for axis-aligned faces, √3 at most), so the
  // factor below is (2w/s + 1.5·(kB-1)/kB) ≈ 1.81 at the default ramp of 4 voxels.
  const double factor = 2.0 * w / s + 1.5 * (kB - 1) / double(kB);
  const double total = double(bd.x()) * bd.y() * bd.z();
  const double bricks = std::min(total, std::max(0.0, surfaceAreaMm2) / (s * s) * factor);
  return tableBytes(bd) + size_t(std::ceil(bricks)) * size_t(kBV);
}

SdfGridView SdfGrid::view() const {
  requireHostBytes();
  return makeView(spec_, brickDims_, table_.data(), pool_.data());
}

SdfGridView SdfGrid::makeView(const GridSpec& spec, const Vec3i& brickDims, const uint32_t* table,
                              const uint8_t* pool) {
  SdfGridView g;
  g.table = table;
  g.pool = pool;
  g.nx = spec.dims.x();
  g.ny = spec.dims.y();
  g.nz = spec.dims.z();
  g.bx = brickDims.x();
  g.by = brickDims.y();
  g.bz = brickDims.z();
  g.ox = spec.origin.x();
  g.oy = spec.origin.y();
  g.oz = spec.origin.z();
  g.voxel = spec.voxel;
  return g;
}

}  // namespace voxcam
