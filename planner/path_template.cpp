#include "planner/path_template.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "core/errors.h"
#include "core/memory.h"
#include "core/parallel.h"

namespace voxcam::planner {

double intervalFromOverlap(const Cutter& cutter, double overlap) {
  if (!(overlap >= 0 && overlap < 1))
    throw InputError("overlap must be a fraction in [0, 1), got " + std::to_string(overlap), "overlap");
  return 2 * cutter.radius() * (1 - overlap);
}

double intervalFromScallop(const Cutter& cutter, double h) {
  if (!(h > 0)) throw InputError("scallop height must be positive", "--scallop");
  double s;
  if (cutter.kind() == CutterKind::Ball) {
    const double R = cutter.radius();
    s = h >= R ? 2 * R : 2 * std::sqrt(2 * R * h - h * h);
  } else {
    s = 2 * cutter.widthAt(h);
  }
  return std::min(s, 0.95 * cutter.diameter());
}

bool Region::contains(double x, double y) const {
  const double gx = (x - layout.origin.x()) / layout.spacing;
  const double gy = (y - layout.origin.y()) / layout.spacing;
  const long i = std::lround(gx), j = std::lround(gy);
  if (i < 0 || j < 0 || i >= layout.nx || j >= layout.ny) return false;
  return inside[size_t(i) + size_t(layout.nx) * size_t(j)] != 0;
}

size_t Region::count() const {
  size_t n = 0;
  for (uint8_t v : inside) n += v;
  return n;
}

namespace {
Region emptyLike(const HeightMap& m) {
  Region r;
  r.layout.origin = m.origin;
  r.layout.spacing = m.spacing;
  r.layout.nx = m.nx;
  r.layout.ny = m.ny;
  r.inside.assign(size_t(m.nx) * m.ny, 0);
  return r;
}
}  // namespace

Region silhouetteRegion(const HeightMap& part, double grow) {
  Region r = emptyLike(part);
  const int nx = part.nx, ny = part.ny;
  auto has = [&](int i, int j) {
    return i >= 0 && j >= 0 && i < nx && j < ny && !std::isnan(part.at(i, j));
  };
  const int g = int(std::floor(grow / part.spacing));
  const double g2 = (grow / part.spacing) * (grow / part.spacing);
  // The disc of cells (di, dj) with di² + dj² ≤ g2 as one span per row: half[g + dj] the largest
  // such |di| (the set is symmetric and contiguous in di), −1 for an empty row.
  std::vector<int> half(size_t(std::max(0, 2 * g + 1)), -1);
  for (int dj = -g; dj <= g; ++dj)
    for (int di = 0; di <= g; ++di)
      if (!(double(di) * di + double(dj) * dj > g2)) half[size_t(g + dj)] = di;
  // Grow from the silhouette's boundary cells only (interior cells are covered already): first
  // each row's boundary cells, then each output row on its own thread, marking its part cells and
  // the spans the discs of the boundary cells within g rows put on it.
  std::vector<std::vector<int>> boundary(static_cast<size_t>(ny));
  parallelFor(
      ny,
      [&](int64_t jj) {
        const int j = int(jj);
        for (int i = 0; i < nx; ++i)
          if (has(i, j) && !(has(i - 1, j) && has(i + 1, j) && has(i, j - 1) && has(i, j + 1)))
            boundary[size_t(j)].push_back(i);
      },
      16);
  parallelFor(
      ny,
      [&](int64_t jj) {
        const int j = int(jj);
        uint8_t* row = r.inside.data() + size_t(nx) * size_t(j);
        for (int i = 0; i < nx; ++i) row[i] = has(i, j);
        for (int dj = -g; dj <= g; ++dj) {
          const int src = j - dj, w = half[size_t(g + dj)];
          if (src < 0 || src >= ny || w < 0) continue;
          for (const int i : boundary[size_t(src)]) {
            const int lo = std::max(0, i - w), hi = std::min(nx - 1, i + w);
            if (lo <= hi) std::fill(row + lo, row + hi + 1, uint8_t(1));
          }
        }
      },
      16);
  return r;
}

Region materialRegion(const HeightMap& blank) {
  Region r = emptyLike(blank);
  for (size_t k = 0; k < blank.z.size(); ++k) r.inside[k] = !std::isnan(blank.z[k]);
  return r;
}

std::vector<TemplatePass> rasterTemplate(const Region& region, const RasterOptions& opts) {
  if (!(opts.interval > 0)) throw InputError("stepover must be positive", "--stepover");
  const double step = opts.pointStep > 0 ? opts.pointStep : 0.5 * region.layout.spacing;
  if (!(step > 0)) throw InputError("point step must be positive", "planner");
  const double a = degToRad(opts.angleDeg);
  const Vec2d d(std::cos(a), std::sin(a)), nrm(-std::sin(a), std::cos(a));
  // Extent of the region's cells along d and nrm: per row on all threads (a million cells took
  // milliseconds on one), then over the rows (min and max are exact: any order gives the same).
  const HeightMap& L = region.layout;
  std::vector<std::array<double, 4>> rowExt(size_t(std::max(L.ny, 0)), {kInf, -kInf, kInf, -kInf});
  parallelFor(
      L.ny,
      [&](int64_t jj) {
        const int j = int(jj);
        std::array<double, 4>& e = rowExt[size_t(j)];
        for (int i = 0; i < L.nx; ++i) {
          if (!region.inside[size_t(i) + size_t(L.nx) * j]) continue;
          const Vec2d p = L.position(i, j);
          e[0] = std::min(e[0], p.dot(d)), e[1] = std::max(e[1], p.dot(d));
          e[2] = std::min(e[2], p.dot(nrm)), e[3] = std::max(e[3], p.dot(nrm));
        }
      },
      16);
  double tmin = kInf, tmax = -kInf, omin = kInf, omax = -kInf;
  for (const auto& e : rowExt) {
    tmin = std::min(tmin, e[0]), tmax = std::max(tmax, e[1]);
    omin = std::min(omin, e[2]), omax = std::max(omax, e[3]);
  }
  std::vector<TemplatePass> out;
  if (!(tmax >= tmin)) return out;
  const double rowsEst = (omax - omin) / opts.interval + 2, ptsEst = (tmax - tmin) / step + 2;
  checkMemory(size_t(rowsEst * ptsEst * 3 * sizeof(Vec3d)),
              "a raster of " + std::to_string(int64_t(rowsEst)) + " rows × " + std::to_string(int64_t(ptsEst)) + " points",
              "use a larger stepover or point step");
  std::vector<double> offsets;
  for (double o = omin; o <= omax + 1e-9; o += opts.interval) offsets.push_back(o);
  if (offsets.back() < omax - 1e-9) offsets.push_back(omax);
  const long npts = long(std::floor((tmax - tmin) / step + 1e-9)) + 1;
  // Rows are independent: built on all threads (a million-point raster), joined in row order.
  std::vector<std::vector<TemplatePass>> rows(offsets.size());
  parallelFor(int64_t(offsets.size()), [&](int64_t rr) {
    const size_t r = size_t(rr);
    std::vector<TemplatePass>& row = rows[r];
    TemplatePass cur;
    cur.row = int(r);
    for (long k = 0; k <= npts; ++k) {
      const double t = std::min(tmin + k * step, tmax);
      const Vec2d p = t * d + offsets[r] * nrm;
      if (region.contains(p.x(), p.y())) {
        cur.pts.push_back(p);
      } else if (!cur.pts.empty()) {
        row.push_back(std::move(cur));
        cur = TemplatePass{int(r), {}};
      }
      if (t >= tmax) break;
    }
    if (!cur.pts.empty()) row.push_back(std::move(cur));
    const bool reverse = opts.milling == Milling::Conventional ||
                         (opts.milling == Milling::Zigzag && (r % 2 == 1));
    if (reverse) {
      std::reverse(row.begin(), row.end());
      for (auto& p : row) std::reverse(p.pts.begin(), p.pts.end());
    }
  }, 16);
  size_t n = 0;
  for (const auto& row : rows) n += row.size();
  out.reserve(n);
  for (auto& row : rows)
    for (auto& p : row) out.push_back(std::move(p));
  return out;
}

}  // namespace voxcam::planner
