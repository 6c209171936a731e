#include "core/height_map.h"

#include <cmath>

#include "core/errors.h"
#include "core/memory.h"

namespace voxcam {

HeightMap::HeightMap(Vec2d o, double s, int nx_, int ny_, float fill)
    : origin(o), spacing(s), nx(nx_), ny(ny_) {
  if (!(s > 0) || !std::isfinite(s)) throw InputError("height map spacing must be positive");
  if (nx_ < 0 || ny_ < 0) throw InputError("height map size must not be negative");
  if (!origin.allFinite()) throw InputError("height map origin must be finite");
  const double bytes = double(nx_) * double(ny_) * sizeof(float);
  checkMemory(size_t(bytes),
              "a " + std::to_string(nx_) + "x" + std::to_string(ny_) + " height map");
  z.assign(size_t(nx_) * size_t(ny_), fill);
}

bool HeightMap::contains(double x, double y) const {
  if (nx <= 0 || ny <= 0) return false;
  const double gx = (x - origin.x()) / spacing, gy = (y - origin.y()) / spacing;
  return gx >= 0 && gy >= 0 && gx <= nx - 1 && gy <= ny - 1;
}

double HeightMap::sample(double x, double y) const {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  if (!contains(x, y)) return kNaN;  // also rejects NaN coordinates
  const double gx = (x - origin.x()) / spacing, gy = (y - origin.y()) / spacing;
  int i0 = int(std::floor(gx)), j0 = int(std::floor(gy));
  i0 = std::min(i0, nx - 1);
  j0 = std::min(j0, ny - 1);
  const double tx = gx - i0, ty = gy - j0;
  // On a grid line only that line's cells count, so a node returns its own value exactly and a
  // NaN beyond a zero weight does not spoil it.
  const int i1 = tx > 0 ? i0 + 1 : i0, j1 = ty > 0 ? j0 + 1 : j0;
  const double z00 = at(i0, j0), z10 = at(i1, j0), z01 = at(i0, j1), z11 = at(i1, j1);
  if (std::isnan(z00) || std::isnan(z10) || std::isnan(z01) || std::isnan(z11)) return kNaN;
  const double a = z00 + tx * (z10 - z00), b = z01 + tx * (z11 - z01);
  return a + ty * (b - a);
}

float HeightMap::maxValue() const {
  float m = std::numeric_limits<float>::quiet_NaN();
  for (float v : z)
    if (!std::isnan(v) && !(v <= m)) m = v;
  return m;
}

float HeightMap::minValue() const {
  float m = std::numeric_limits<float>::quiet_NaN();
  for (float v : z)
    if (!std::isnan(v) && !(v >= m)) m = v;
  return m;
}

}  // namespace voxcam
