#include "planner/relief/field_grid.h"

#include <algorithm>
#include <cmath>

#include "core/errors.h"
#include "core/memory.h"

namespace voxcam::relief {

double FieldGrid::sample(double x, double v) const {
  double fi = std::clamp((x - x0) / sx, 0.0, double(nx - 1));
  double fj = (v - v0) / sv;
  int i = std::min(int(fi), nx - 2 < 0 ? 0 : nx - 2);
  const double ti = nx > 1 ? fi - i : 0;
  int j, j1;
  double tj;
  if (periodicV) {
    fj -= std::floor(fj / nv) * nv;
    j = std::min(int(fj), nv - 1);
    tj = fj - j;
    j1 = (j + 1) % nv;
  } else {
    fj = std::clamp(fj, 0.0, double(nv - 1));
    j = std::min(int(fj), nv - 2 < 0 ? 0 : nv - 2);
    tj = nv > 1 ? fj - j : 0;
    j1 = std::min(j + 1, nv - 1);
  }
  const int i1 = std::min(i + 1, nx - 1);
  const double a = at(i, j) * (1 - ti) + at(i1, j) * ti;
  const double b = at(i, j1) * (1 - ti) + at(i1, j1) * ti;
  return a * (1 - tj) + b * tj;
}

float FieldGrid::minZ() const { return *std::min_element(z.begin(), z.end()); }
float FieldGrid::maxZ() const { return *std::max_element(z.begin(), z.end()); }

namespace {

void clampAll(std::vector<float>& z, double lo, double hi) {
  for (float& v : z) v = float(std::clamp(double(v), lo, hi));
}

void checkSize(double nx, double nv) {
  if (nx * nv > 4e8)
    throw ResourceError("the fine height grid would have " + std::to_string(nx * nv) +
                            " samples; use a larger --grid",
                        "--grid");
  checkMemory(size_t(nx * nv) * 12, "fine height grid");
}

}  // namespace

FieldGrid flatField(const BSplineSurface& s, double spacing, double lo, double hi) {
  if (!(spacing > 0)) throw UsageError("grid spacing must be positive", "--grid");
  FieldGrid f;
  const double cx = std::max(1.0, std::round(s.width() / spacing));
  const double cv = std::max(1.0, std::round(s.height() / spacing));
  f.nx = int(cx) + 1;
  f.nv = int(cv) + 1;
  f.sx = s.width() / cx;
  f.sv = s.height() / cv;
  checkSize(f.nx, f.nv);
  std::vector<double> xs(size_t(f.nx)), ys(size_t(f.nv));
  for (int i = 0; i < f.nx; ++i) xs[size_t(i)] = f.x(i);
  for (int j = 0; j < f.nv; ++j) ys[size_t(j)] = f.v(j);
  f.z = s.sample(xs, ys);
  clampAll(f.z, lo, hi);
  return f;
}

FieldGrid cylinderField(const BSplineSurface& s, double spacing, bool periodic, double lo,
                        double hi) {
  if (!(spacing > 0)) throw UsageError("grid spacing must be positive", "--grid");
  FieldGrid f;
  const double cx = std::max(1.0, std::round(s.width() / spacing));
  f.nx = int(cx) + 1;
  f.sx = s.width() / cx;
  const double cv = std::max(2.0, std::round(s.height() / spacing));
  f.periodicV = periodic;
  f.nv = periodic ? int(cv) : int(cv) + 1;
  f.sv = s.height() / cv;
  checkSize(f.nx, f.nv);
  std::vector<double> xs(size_t(f.nx)), ys(size_t(f.nv));
  for (int i = 0; i < f.nx; ++i) xs[size_t(i)] = f.x(i);
  for (int j = 0; j < f.nv; ++j) ys[size_t(j)] = s.height() - f.v(j);
  f.z = s.sample(xs, ys);
  clampAll(f.z, lo, hi);
  return f;
}

HeightMap toHeightMap(const FieldGrid& f) {
  if (std::abs(f.sx - f.sv) > 1e-9 * f.sx) throw InternalError("toHeightMap needs a square grid");
  HeightMap m(Vec2d(f.x0, f.v0), f.sx, f.nx, f.nv, 0.f);
  m.z = f.z;
  return m;
}

}  // namespace voxcam::relief
