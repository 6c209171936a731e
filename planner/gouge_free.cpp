#include "planner/gouge_free.h"

#include <algorithm>
#include <atomic>
#include <cmath>

#include "core/errors.h"
#include "core/memory.h"
#include "planner/raycast_device.h"

namespace voxcam::planner {

using detail::kNoMaterial;

namespace {

// Height of the cutter grown by A above its (real) tip at radius r (see makeDropKernel).
double grownHeight(const Cutter& c, double r, double A) {
  if (A <= 0) return c.heightAt(r);
  const double R = c.radius();
  if (r > R + A) return kInf;
  // Minimum over profile radii ρ of h(ρ) − √(A² − (r − ρ)²); the profile is monotone, so a fine
  // sampling plus the exact end points is enough for an allowance (stock to leave, not a bound).
  const double lo = std::max(0.0, r - A), hi = std::min(R, r + A);
  double best = kInf;
  constexpr int kSteps = 256;
  for (int s = 0; s <= kSteps; ++s) {
    const double rho = lo + (hi - lo) * s / kSteps;
    const double dr = r - rho;
    const double h = c.heightAt(rho) - std::sqrt(std::max(0.0, A * A - dr * dr));
    best = std::min(best, h);
  }
  return best;
}

// Largest float not above x, so a stencil height never lifts the cutter less than it should.
float floatDown(double x) {
  float f = float(x);
  if (double(f) > x) f = std::nextafter(f, -std::numeric_limits<float>::infinity());
  return f;
}

}  // namespace

DropKernel makeDropKernel(const Cutter& cutter, double spacing, int sub, double allowance) {
  if (sub < 1 || sub > 64) throw InputError("lattice subdivision must be in 1..64", "planner");
  if (!(spacing > 0)) throw InputError("height map spacing must be positive", "planner");
  if (allowance < 0) throw InputError("allowance must not be negative", "--allowance");
  {
    const double cells = kPi * std::pow(cutter.radius() / spacing + allowance / spacing + 2, 2);
    checkMemory(size_t(double(sub) * sub * cells * (sizeof(float) + 4.0)),
                "the cutter stencil (" + cutter.describe() + " over " + std::to_string(spacing) + " mm cells)",
                "use a coarser ray spacing or fewer lattice points per cell");
  }
  DropKernel k;
  k.sub = sub;
  k.spacing = spacing;
  k.radius = cutter.radius() + allowance;
  k.reach = int(std::ceil(k.radius / spacing)) + 1;
  // The sub² offset sets are independent: built on all threads (a ball's 16 sets of ~4000
  // cells took 6 ms on one), then joined in set order, as the serial loop made them.
  struct Set {
    std::vector<detail::KernelRow> rows;  // off: into this set's hs until joined
    std::vector<float> hs;
  };
  std::vector<Set> sets(size_t(sub) * size_t(sub));
  parallelFor(
      int64_t(sets.size()),
      [&](int64_t q) {
        const int fx = int(q % sub), fy = int(q / sub);
        Set& set = sets[size_t(q)];
        const double ox = double(fx) / sub, oy = double(fy) / sub;  // CL offset inside its cell
        for (int dj = -k.reach; dj <= k.reach; ++dj) {
          const double dy = (dj - oy) * spacing;
          int first = 0, count = 0;
          const size_t start = set.hs.size();
          for (int di = -k.reach; di <= k.reach; ++di) {
            const double dx = (di - ox) * spacing;
            const double r = std::sqrt(dx * dx + dy * dy);
            if (r > k.radius) {
              if (count) break;  // a disc: one contiguous run per row
              continue;
            }
            const double h = grownHeight(cutter, r, allowance);
            if (!std::isfinite(h)) continue;
            if (!count) first = di;
            ++count;
            set.hs.push_back(floatDown(h));
          }
          if (count) set.rows.push_back({dj, first, count, int(start)});
        }
      },
      1);
  k.setStart.push_back(0);
  for (Set& set : sets) {
    for (detail::KernelRow r : set.rows) {
      r.off += int(k.h.size());
      k.rows.push_back(r);
    }
    k.h.insert(k.h.end(), set.hs.begin(), set.hs.end());
    k.setStart.push_back(int(k.rows.size()));
  }
  return k;
}

namespace {

// One cell of guardSteepJumps, every neighbour bounds-checked (the border cells, and the
// reference of WallGuard.InteriorPathMatchesTheReference).
float guardedCell(const HeightMap& map, int i, int j, double minJump) {
  const float z = map.at(i, j);
  float up = z;
  for (int dj = -1; dj <= 1; ++dj)
    for (int di = -1; di <= 1; ++di) {
      const int a = i + di, b = j + dj;
      if ((di == 0 && dj == 0) || a < 0 || b < 0 || a >= map.nx || b >= map.ny) continue;
      const float n = map.at(a, b);
      if (std::isnan(n)) continue;
      if (std::isnan(z))
        up = std::isnan(up) ? n : std::max(up, n);  // air next to material: its wall
      else if (n - z > minJump && n > up)
        up = n;
    }
  return up;
}

HeightMap guardSteepJumpsImpl(const HeightMap& map, double minJump, bool interiorPath) {
  HeightMap out = map;
  const int nx = map.nx, ny = map.ny;
  // The smallest float above minJump: for a float d, d > minJump (as a double) ⇔ d ≥ jumpF.
  float jumpF = float(minJump);
  if (double(jumpF) <= minJump)
    jumpF = std::nextafter(jumpF, std::numeric_limits<float>::infinity());
  parallelFor(
      ny,
      [&](int64_t jj) {
        const int j = int(jj);
        float* o = out.z.data() + size_t(nx) * size_t(j);
        if (!interiorPath || j == 0 || j == ny - 1 || nx < 3) {
          for (int i = 0; i < nx; ++i) o[i] = guardedCell(map, i, j, minJump);
          return;
        }
        o[0] = guardedCell(map, 0, j, minJump);
        o[nx - 1] = guardedCell(map, nx - 1, j, minJump);
        // Inside: the same outcome without bounds checks or branches, all in float, so the
        // loop vectorizes. Both paths take a neighbour only when it is strictly larger, in the
        // same neighbour order, so ties (±0) resolve alike: air takes its highest material
        // neighbour (none: stays NaN), material the highest neighbour more than minJump above
        // it, or itself. NaN neighbours fail every comparison.
        const float* p = map.z.data() + size_t(nx) * size_t(j);
        const ptrdiff_t r = nx;
        const int n1 = nx - 1;
        for (int i = 1; i < n1; ++i) {
          const float z = p[i];
          float air = -std::numeric_limits<float>::infinity(), wall = z;
          bool any = false;
          const auto see = [&](float n) {
            any |= !std::isnan(n);
            air = n > air ? n : air;
            wall = (n - z >= jumpF) & (n > wall) ? n : wall;
          };
          see(p[i - r - 1]), see(p[i - r]), see(p[i - r + 1]), see(p[i - 1]);
          see(p[i + 1]), see(p[i + r - 1]), see(p[i + r]), see(p[i + r + 1]);
          o[i] = std::isnan(z) ? (any ? air : z) : wall;
        }
      },
      8);
  return out;
}

}  // namespace

HeightMap guardSteepJumps(const HeightMap& map, double minJump) {
  return guardSteepJumpsImpl(map, minJump, true);
}

namespace detail {
HeightMap guardSteepJumpsReference(const HeightMap& map, double minJump) {
  return guardSteepJumpsImpl(map, minJump, false);
}
}  // namespace detail

DropMap::DropMap(const HeightMap& map, const DropKernel& kernel) : kernel_(&kernel) {
  if (std::abs(map.spacing - kernel.spacing) > 1e-12 * map.spacing)
    throw InternalError("drop kernel spacing differs from the height map's");
  layout_.origin = map.origin;
  layout_.spacing = map.spacing;
  layout_.nx = map.nx;
  layout_.ny = map.ny;
  pad_ = 2 * kernel.reach + 2;  // see DropView::margin
  pitch_ = map.nx + 2 * pad_;
  data_.assign(size_t(pitch_) * size_t(map.ny + 2 * pad_), kNoMaterial);
  // Row by row on all threads: two maps of ~1M cells are made in every plan.
  parallelFor(
      map.ny,
      [&](int64_t jj) {
        const int j = int(jj);
        float* row = data_.data() + size_t(pad_) + size_t(pitch_) * size_t(j + pad_);
        for (int i = 0; i < map.nx; ++i) {
          const float v = map.at(i, j);
          row[i] = std::isnan(v) ? kNoMaterial : v;
        }
      },
      16);
}

detail::DropView DropMap::view() const {
  detail::DropView v;
  v.map = data_.data();
  v.nx = layout_.nx;
  v.ny = layout_.ny;
  v.pad = pad_;
  v.margin = pad_ - kernel_->reach;
  v.pitch = pitch_;
  v.sub = kernel_->sub;
  v.setStart = kernel_->setStart.data();
  v.rows = kernel_->rows.data();
  v.h = kernel_->h.data();
  return v;
}

void DropMap::latticeOf(double x, double y, long long& a, long long& b) const {
  const double step = latticeStep();
  a = std::llround((x - layout_.origin.x()) / step);
  b = std::llround((y - layout_.origin.y()) / step);
}

Vec2d DropMap::positionOf(long long a, long long b) const {
  const double step = latticeStep();
  return layout_.origin + Vec2d(double(a) * step, double(b) * step);
}

void DropMap::stamp(long long a, long long b, float z) {
  const detail::DropView d = view();
  const long long ci = detail::floorDiv(a, d.sub), cj = detail::floorDiv(b, d.sub);
  if (!detail::insideMargin(d, ci, cj)) return;
  const int f = int(a - ci * d.sub) + d.sub * int(b - cj * d.sub);
  for (int r = d.setStart[f]; r < d.setStart[f + 1]; ++r) {
    const detail::KernelRow row = d.rows[r];
    float* hp = data_.data() + (cj + pad_ + row.dj) * pitch_ + (ci + pad_ + row.i0);
    for (int q = 0; q < row.n; ++q) {
      const float bottom = z + d.h[row.off + q];
      std::atomic_ref<float> cell(hp[q]);
      float cur = cell.load(std::memory_order_relaxed);
      while (bottom < cur && !cell.compare_exchange_weak(cur, bottom, std::memory_order_relaxed)) {
      }
    }
  }
}

HeightMap DropMap::heightMap() const {
  HeightMap m(layout_.origin, layout_.spacing, layout_.nx, layout_.ny);
  for (int j = 0; j < m.ny; ++j)
    for (int i = 0; i < m.nx; ++i) {
      const float v = data_[size_t(i + pad_) + size_t(pitch_) * (j + pad_)];
      m.at(i, j) = v <= 0.5f * kNoMaterial ? std::numeric_limits<float>::quiet_NaN() : v;
    }
  return m;
}

void dropPoints(const DropRequest& req, std::vector<Vec3d>& pts, Backend backend) {
  if (!req.part) throw InternalError("dropPoints without a part map");
  if (resolveBackend(backend) == Backend::Cuda) return dropPointsCuda(req, pts);
  const detail::DropView part = req.part->view();
  const bool limit = req.blank && std::isfinite(req.depthOfCut);
  const detail::DropView blank = limit ? req.blank->view() : part;
  parallelFor(
      int64_t(pts.size()),
      [&](int64_t n) {
        Vec3d& p = pts[size_t(n)];
        long long a, b;
        req.part->latticeOf(p.x(), p.y(), a, b);
        const Vec2d q = req.part->positionOf(a, b);
        double z = detail::dropZ(part, a, b);
        if (limit) {
          const float zb = detail::dropZ(blank, a, b);
          if (zb > 0.5f * kNoMaterial) z = std::max(z, double(zb) - req.depthOfCut);
        }
        z = std::max(z, req.floorZ);
        p = Vec3d(q.x(), q.y(), z);
      },
      256);
}

void stampPoints(DropMap& blank, const std::vector<Vec3d>& pts, Backend backend) {
  if (resolveBackend(backend) == Backend::Cuda) return stampPointsCuda(blank, pts);
  parallelFor(
      int64_t(pts.size()),
      [&](int64_t n) {
        long long a, b;
        blank.latticeOf(pts[size_t(n)].x(), pts[size_t(n)].y(), a, b);
        blank.stamp(a, b, float(pts[size_t(n)].z()));
      },
      256);
}

namespace detail {

std::vector<long long> latticeIndices(const DropMap& m, const std::vector<Vec3d>& pts) {
  std::vector<long long> ab(2 * pts.size());
  parallelFor(
      int64_t(pts.size()),
      [&](int64_t k) { m.latticeOf(pts[size_t(k)].x(), pts[size_t(k)].y(), ab[2 * k], ab[2 * k + 1]); },
      4096);
  return ab;
}

void finishDrops(const DropRequest& req, const long long* ab, const float* zp, const float* zb,
                 std::vector<Vec3d>& pts) {
  const bool limit = zb && req.blank && std::isfinite(req.depthOfCut);
  parallelFor(
      int64_t(pts.size()),
      [&](int64_t kk) {
        const size_t k = size_t(kk);
        const Vec2d q = req.part->positionOf(ab[2 * k], ab[2 * k + 1]);
        double z = zp[k];
        if (limit && zb[k] > 0.5f * kNoMaterial) z = std::max(z, double(zb[k]) - req.depthOfCut);
        z = std::max(z, req.floorZ);
        pts[k] = Vec3d(q.x(), q.y(), z);
      },
      4096);
}

}  // namespace detail

#if !defined(VOXCAM_HAVE_CUDA)
// DeviceSdfGrid (raycast_device.h) has no host fallback: without CUDA it cannot be made.
struct DeviceSdfGrid::Impl {};
DeviceSdfGrid::DeviceSdfGrid(const SdfGrid&) {
  throw NotImplementedError("ray casting on CUDA: this build has no CUDA kernels");
}
DeviceSdfGrid::~DeviceSdfGrid() = default;
HeightMap DeviceSdfGrid::cast(const MachiningPlane&, const HeightMap&, const RaycastOptions&) const {
  throw NotImplementedError("ray casting on CUDA: this build has no CUDA kernels");
}

void dropPointsCuda(const DropRequest&, std::vector<Vec3d>&) {
  throw NotImplementedError("the gouge-free update on CUDA: this build has no CUDA kernels");
}
void stampPointsCuda(DropMap&, const std::vector<Vec3d>&) {
  throw NotImplementedError("blank stamping on CUDA: this build has no CUDA kernels");
}
#endif

}  // namespace voxcam::planner
