#include "core/surface_solid.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "core/blank_spec.h"
#include "core/errors.h"

namespace voxcam {

namespace {

uint64_t edgeKey(int a, int b) {
  const uint32_t lo = uint32_t(std::min(a, b)), hi = uint32_t(std::max(a, b));
  return (uint64_t(hi) << 32) | lo;
}

// Twice the signed area of a triangle projected on XY (> 0: counter-clockwise seen from +Z).
double projectedArea2(const Mesh& m, size_t t) {
  const Vec3d a = m.corner(t, 0), b = m.corner(t, 1), c = m.corner(t, 2);
  return (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
}

// Whether two triangles cover one point of the XY plane (a helicoid, a folded sheet: every facet
// faces up yet the surface is not single-valued). Sampled at the centres of a grid of about 4M
// cells over the bounds, each centre tested against the triangles whose box holds it, shrunk by a
// relative 1e-9 so neighbours sharing an edge do not both count a centre on it.
bool overlapsInPlan(const Mesh& s) {
  const Aabb b = s.bounds();
  const double w = b.max.x() - b.min.x(), h = b.max.y() - b.min.y();
  if (!(w > 0) || !(h > 0)) return false;
  const double cell = std::sqrt(w * h / 4.0e6);
  const int nx = std::max(1, int(std::ceil(w / cell))), ny = std::max(1, int(std::ceil(h / cell)));
  std::vector<uint8_t> hits(size_t(nx) * size_t(ny), 0);
  for (size_t t = 0; t < s.size(); ++t) {
    const Vec3d a = s.corner(t, 0), bb = s.corner(t, 1), c = s.corner(t, 2);
    const double area2 = projectedArea2(s, t);
    if (area2 == 0) continue;
    const int i0 =
        std::max(0, int(std::floor((std::min({a.x(), bb.x(), c.x()}) - b.min.x()) / cell)));
    const int i1 =
        std::min(nx - 1, int(std::floor((std::max({a.x(), bb.x(), c.x()}) - b.min.x()) / cell)));
    const int j0 =
        std::max(0, int(std::floor((std::min({a.y(), bb.y(), c.y()}) - b.min.y()) / cell)));
    const int j1 =
        std::min(ny - 1, int(std::floor((std::max({a.y(), bb.y(), c.y()}) - b.min.y()) / cell)));
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        const double x = b.min.x() + (i + 0.5) * cell, y = b.min.y() + (j + 0.5) * cell;
        // Barycentric weights of (x, y), each relative to the whole: all > 1e-9 strictly inside.
        const double w0 = ((bb.x() - x) * (c.y() - y) - (bb.y() - y) * (c.x() - x)) / area2;
        const double w1 = ((c.x() - x) * (a.y() - y) - (c.y() - y) * (a.x() - x)) / area2;
        const double w2 = 1 - w0 - w1;
        if (w0 <= 1e-9 || w1 <= 1e-9 || w2 <= 1e-9) continue;
        uint8_t& hcount = hits[size_t(j) * size_t(nx) + size_t(i)];
        if (hcount) return true;
        hcount = 1;
      }
  }
  return false;
}

struct EdgeUse {
  int a = 0, b = 0;  // the first use's direction a -> b
  int uses = 0;
  bool opposite = true;  // every second use runs b -> a
};

// Checks the surface and returns +1 when it faces up as wound, -1 when it faces down (flip it);
// 0 when it is not a height field (`why` says why). `boundary` gets the boundary edges in the
// surface's own winding.
int classify(const Mesh& s, std::vector<std::pair<int, int>>* boundary, std::string* why) {
  auto fail = [&](const std::string& w) {
    if (why) *why = w;
    return 0;
  };
  if (s.triangles.empty()) return fail("the mesh has no triangles");
  std::unordered_map<uint64_t, EdgeUse> edges;
  edges.reserve(s.size() * 2);
  for (size_t t = 0; t < s.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const int a = s.triangles[t][k], b = s.triangles[t][(k + 1) % 3];
      EdgeUse& e = edges[edgeKey(a, b)];
      if (e.uses == 0) {
        e.a = a;
        e.b = b;
      } else if (e.a != b) {
        e.opposite = false;
      }
      ++e.uses;
    }
  }
  size_t open = 0;
  for (const auto& [key, e] : edges) {
    if (e.uses > 2) return fail("an edge is shared by more than two triangles (non-manifold)");
    if (e.uses == 2 && !e.opposite) return fail("neighbouring triangles are wound inconsistently");
    if (e.uses == 1) {
      ++open;
      if (boundary) boundary->emplace_back(e.a, e.b);
    }
  }
  if (open == 0) return fail("it has no boundary (a closed mesh, not an open surface)");
  double sum = 0;
  for (size_t t = 0; t < s.size(); ++t) sum += projectedArea2(s, t);
  if (sum == 0) return fail("its triangles project to no area in XY (a vertical surface)");
  const int sense = sum > 0 ? 1 : -1;
  // The hash map's order is the library's: sorted, the walls come out the same everywhere.
  if (boundary) std::sort(boundary->begin(), boundary->end());
  // Every triangle strictly up: a vertical one (a wall, an open box's side) has no single height
  // over its footprint, and the walls added below would overlap it.
  for (size_t t = 0; t < s.size(); ++t) {
    const double a2 = sense * projectedArea2(s, t);
    if (a2 < 0)
      return fail("triangle " + std::to_string(t) +
                  " faces down where the rest faces up (an overhang: not single-valued in Z)");
    if (a2 == 0)
      return fail("triangle " + std::to_string(t) + " is vertical (no single height over it)");
  }
  if (overlapsInPlan(s)) return fail("parts of it lie above one another (overlapping in XY)");
  return sense;
}

}  // namespace

bool isHeightFieldSurface(const Mesh& surface, std::string* why) {
  return classify(surface, nullptr, why) != 0;
}

Mesh solidBelowSurface(const Mesh& surface, double bottomZ, const std::string& where) {
  std::vector<std::pair<int, int>> boundary;
  std::string why;
  const int sense = classify(surface, &boundary, &why);
  if (sense == 0) throw InputError("part surface is not single-valued in Z: " + why, where);
  if (!(bottomZ < surface.bounds().min.z()))
    throw InputError("part surface: the solid's bottom must lie below the surface", where);
  const int n = int(surface.vertices.size());
  Mesh m;
  m.vertices = surface.vertices;
  m.vertices.reserve(size_t(2 * n));
  for (int i = 0; i < n; ++i) {
    const Vec3d& p = surface.vertices[size_t(i)];
    m.vertices.emplace_back(p.x(), p.y(), bottomZ);
  }
  m.triangles.reserve(2 * surface.size() + 2 * boundary.size());
  // The top faces up, the bottom (the same triangles at bottomZ) down.
  for (const Eigen::Vector3i& t : surface.triangles) {
    const Eigen::Vector3i up = sense > 0 ? t : Eigen::Vector3i(t[0], t[2], t[1]);
    m.triangles.push_back(up);
    m.triangles.emplace_back(up[0] + n, up[2] + n, up[1] + n);
  }
  // A boundary edge a -> b of the up-facing top has the top on its left seen from +Z, so the
  // wall (a, a', b), (b, a', b') faces out to its right.
  for (auto [a, b] : boundary) {
    if (sense < 0) std::swap(a, b);
    m.triangles.emplace_back(a, a + n, b);
    m.triangles.emplace_back(b, a + n, b + n);
  }
  return m;
}

Mesh solidBelowSurfaceOnBlank(const Mesh& surface, const std::string& blank,
                              const std::string& where) {
  const double surfaceBottom = surface.bounds().min.z();
  double bottom = surfaceBottom - 1.0;
  if (blank.rfind("box:", 0) == 0) {
    const BlankSpec b = BlankSpec::parse(blank);
    if (b.box.min.z() < surfaceBottom) bottom = b.box.min.z();
  }
  return solidBelowSurface(surface, bottom, where);
}

}  // namespace voxcam
