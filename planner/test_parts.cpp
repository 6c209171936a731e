#include "planner/test_parts.h"

#include <cmath>

#include "core/errors.h"

namespace voxcam::planner {

Mesh sphereMesh(const Vec3d& c, double r, int rings, int segments) {
  if (rings < 3 || segments < 3 || !(r > 0)) throw InputError("bad sphere parameters", "sphereMesh");
  Mesh m;
  m.vertices.push_back(c + Vec3d(0, 0, r));
  for (int i = 1; i < rings; ++i) {
    const double th = kPi * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double ph = 2 * kPi * j / segments;
      m.vertices.push_back(c + r * Vec3d(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)));
    }
  }
  m.vertices.push_back(c - Vec3d(0, 0, r));
  const int south = int(m.vertices.size()) - 1;
  auto ring = [&](int i, int j) { return 1 + (i - 1) * segments + (j % segments); };
  for (int j = 0; j < segments; ++j) m.triangles.emplace_back(0, ring(1, j), ring(1, j + 1));
  for (int i = 1; i + 1 < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      m.triangles.emplace_back(ring(i, j), ring(i + 1, j), ring(i + 1, j + 1));
      m.triangles.emplace_back(ring(i, j), ring(i + 1, j + 1), ring(i, j + 1));
    }
  for (int j = 0; j < segments; ++j) m.triangles.emplace_back(south, ring(rings - 1, j + 1), ring(rings - 1, j));
  return m;
}

Mesh boxMesh(const Aabb& b) {
  Mesh m;
  for (int k = 0; k < 8; ++k)
    m.vertices.emplace_back(k & 1 ? b.max.x() : b.min.x(), k & 2 ? b.max.y() : b.min.y(),
                            k & 4 ? b.max.z() : b.min.z());
  const int f[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : f) {
    m.triangles.emplace_back(q[0], q[1], q[2]);
    m.triangles.emplace_back(q[0], q[2], q[3]);
  }
  return m;
}

Mesh heightFieldMesh(const std::function<double(double, double)>& f, double x0, double x1,
                     double y0, double y1, int n, int m, double zBottom) {
  if (n < 1 || m < 1 || !(x1 > x0) || !(y1 > y0)) throw InputError("bad height field", "heightFieldMesh");
  Mesh out;
  const int w = n + 1, h = m + 1;
  out.vertices.reserve(size_t(2 * w * h));
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      const double x = x0 + (x1 - x0) * i / n, y = y0 + (y1 - y0) * j / m;
      out.vertices.emplace_back(x, y, f(x, y));
    }
  const int base = w * h;
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      const Vec3d& t = out.vertices[size_t(i + w * j)];
      out.vertices.emplace_back(t.x(), t.y(), zBottom);
    }
  auto top = [&](int i, int j) { return i + w * j; };
  auto bot = [&](int i, int j) { return base + i + w * j; };
  out.triangles.reserve(size_t(4 * n * m + 4 * (n + m)));
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < n; ++i) {
      out.triangles.emplace_back(top(i, j), top(i + 1, j), top(i + 1, j + 1));
      out.triangles.emplace_back(top(i, j), top(i + 1, j + 1), top(i, j + 1));
      out.triangles.emplace_back(bot(i, j), bot(i + 1, j + 1), bot(i + 1, j));
      out.triangles.emplace_back(bot(i, j), bot(i, j + 1), bot(i + 1, j + 1));
    }
  // Side walls, outward.
  for (int i = 0; i < n; ++i) {
    out.triangles.emplace_back(top(i, 0), bot(i, 0), bot(i + 1, 0));
    out.triangles.emplace_back(top(i, 0), bot(i + 1, 0), top(i + 1, 0));
    out.triangles.emplace_back(top(i, m), bot(i + 1, m), bot(i, m));
    out.triangles.emplace_back(top(i, m), top(i + 1, m), bot(i + 1, m));
  }
  for (int j = 0; j < m; ++j) {
    out.triangles.emplace_back(top(0, j), bot(0, j + 1), bot(0, j));
    out.triangles.emplace_back(top(0, j), top(0, j + 1), bot(0, j + 1));
    out.triangles.emplace_back(top(n, j), bot(n, j), bot(n, j + 1));
    out.triangles.emplace_back(top(n, j), bot(n, j + 1), top(n, j + 1));
  }
  return out;
}

}  // namespace voxcam::planner
