#include "planner/relief/relief_part.h"

#include <cmath>

#include "core/errors.h"
#include "planner/test_parts.h"

namespace voxcam::relief {

namespace {

int strideFor(double cells, size_t maxTriangles) {
  return std::max(1, int(std::ceil(std::sqrt(cells * 2.2 / double(maxTriangles)))));
}

}  // namespace

Mesh flatPartMesh(const FieldGrid& f, double zBottom, size_t maxTriangles) {
  if (!(zBottom < f.minZ()))
    throw InputError("part bottom must lie below the relief", "--part-out");
  const int st = strideFor(double(f.nx) * f.nv * 2, maxTriangles);
  const int n = std::max(1, (f.nx - 1) / st), m = std::max(1, (f.nv - 1) / st);
  return planner::heightFieldMesh([&](double x, double y) { return f.sample(x, y); }, f.x0,
                                  f.xEnd(), f.v0, f.vEnd(), n, m, zBottom);
}

Mesh cylinderPartMesh(const FieldGrid& f, double R, size_t maxTriangles) {
  if (!(R + f.minZ() > 0)) throw InputError("relief deeper than the cylinder radius", "--depth");
  const int st = strideFor(double(f.nx) * (2 * kPi * R / f.sv), maxTriangles);
  const int n = std::max(1, (f.nx - 1) / st);
  // Angles: the image samples (every st-th), then the rest of the turn at the same step.
  std::vector<double> s;  // arc length at R
  const double ds = f.sv * st, turn = 2 * kPi * R;
  const double imageEnd = f.periodicV ? turn : f.vEnd();
  for (double v = 0; v < imageEnd - 1e-9 * turn; v += ds) s.push_back(v);
  if (!f.periodicV) {
    s.push_back(imageEnd);
    const int rest = int(std::ceil((turn - imageEnd) / ds - 1e-9));
    for (int k = 1; k < rest; ++k) s.push_back(imageEnd + (turn - imageEnd) * k / rest);
  }
  const int m = int(s.size());
  if (m < 3) throw InputError("cylinder part needs at least 3 segments", "--part-out");
  Mesh out;
  out.vertices.reserve(size_t(n + 1) * size_t(m) + 2);
  for (int i = 0; i <= n; ++i) {
    const double x = f.x0 + (f.xEnd() - f.x0) * i / n;
    for (int j = 0; j < m; ++j) {
      const bool onImage = f.periodicV || s[size_t(j)] <= imageEnd + 1e-9;
      const double rho = R + (onImage ? f.sample(x, s[size_t(j)]) : 0.0);
      const double phi = s[size_t(j)] / R;
      // The simulator looks a workpiece point P up at R_x(−A)·P: the point under a tool at angle
      // A and tip radius Z is (x, −Z sin A, Z cos A).
      out.vertices.emplace_back(x, -rho * std::sin(phi), rho * std::cos(phi));
    }
  }
  auto v = [&](int i, int j) { return i * m + ((j % m) + m) % m; };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      out.triangles.emplace_back(v(i, j), v(i, j + 1), v(i + 1, j + 1));
      out.triangles.emplace_back(v(i, j), v(i + 1, j + 1), v(i + 1, j));
    }
  const int c0 = int(out.vertices.size());
  out.vertices.emplace_back(f.x0, 0, 0);
  const int c1 = int(out.vertices.size());
  out.vertices.emplace_back(f.xEnd(), 0, 0);
  for (int j = 0; j < m; ++j) {
    out.triangles.emplace_back(c0, v(0, j + 1), v(0, j));
    out.triangles.emplace_back(c1, v(n, j), v(n, j + 1));
  }
  return out;
}

}  // namespace voxcam::relief
