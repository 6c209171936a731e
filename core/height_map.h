#pragma once
// HeightMap: a regular grid of heights over the machining plane — z for 3-axis work, radius for
// cylinders. Cell (i, j) sits at origin + spacing·(i, j). NaN marks "no surface under this cell".
#include <vector>

#include "core/math.h"

namespace voxcam {

struct HeightMap {
  Vec2d origin = Vec2d::Zero();
  double spacing = 1.0;
  int nx = 0, ny = 0;
  std::vector<float> z;  // nx * ny, i fastest

  HeightMap() = default;
  // Throws InputError for spacing <= 0 or a negative size, ResourceError over the memory budget.
  HeightMap(Vec2d o, double s, int nx_, int ny_, float fill = std::numeric_limits<float>::quiet_NaN());
  float& at(int i, int j) { return z[size_t(i) + size_t(nx) * size_t(j)]; }
  float at(int i, int j) const { return z[size_t(i) + size_t(nx) * size_t(j)]; }
  Vec2d position(int i, int j) const { return origin + spacing * Vec2d(i, j); }
  bool contains(double x, double y) const;
  // Bilinear height at (x, y); NaN outside or where a neighbouring cell is NaN.
  double sample(double x, double y) const;
  float maxValue() const;  // ignoring NaN; NaN when all are NaN
  float minValue() const;
};

}  // namespace voxcam
