#include "core/mesh_check.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/box_intersection_d.h>
#include <CGAL/intersections.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <numeric>
#include <sstream>
#include <unordered_map>
#include <unordered_set>

#include "core/errors.h"

namespace voxcam {

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Triangle = K::Triangle_3;

Point toCgal(const Vec3d& p) { return Point(p.x(), p.y(), p.z()); }

// Zero area (exactly collinear corners, a robust predicate) or a repeated vertex index.
bool isDegenerate(const Mesh& m, size_t t) {
  const auto& f = m.triangles[t];
  if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2]) return true;
  return CGAL::collinear(toCgal(m.vertices[f[0]]), toCgal(m.vertices[f[1]]),
                         toCgal(m.vertices[f[2]]));
}

uint64_t edgeKey(int a, int b) {
  const auto lo = static_cast<uint32_t>(std::min(a, b)), hi = static_cast<uint32_t>(std::max(a, b));
  return (uint64_t(lo) << 32) | hi;
}

struct EdgeUse {
  int count = 0;
  int forward = 0;  // uses traversing it from the lower to the higher index
  int face0 = -1, face1 = -1;
};

// Edge table over the non-degenerate faces: a zero-area face bounds nothing, so a crack that only
// a sliver closes counts as a hole (and a repeated-index face has no proper edges at all).
std::unordered_map<uint64_t, EdgeUse> buildEdges(const Mesh& m, const std::vector<char>& skip) {
  std::unordered_map<uint64_t, EdgeUse> edges;
  edges.reserve(m.triangles.size() * 2);
  for (size_t t = 0; t < m.triangles.size(); ++t) {
    if (!skip.empty() && skip[t]) continue;
    const auto& f = m.triangles[t];
    for (int k = 0; k < 3; ++k) {
      const int a = f[k], b = f[(k + 1) % 3];
      EdgeUse& e = edges[edgeKey(a, b)];
      if (e.count == 0)
        e.face0 = static_cast<int>(t);
      else if (e.count == 1)
        e.face1 = static_cast<int>(t);
      ++e.count;
      if (a < b) ++e.forward;
    }
  }
  return edges;
}

std::array<int, 3> sortedFace(const Eigen::Vector3i& f) {
  std::array<int, 3> s{f[0], f[1], f[2]};
  std::sort(s.begin(), s.end());
  return s;
}

struct FaceHash {
  size_t operator()(const std::array<int, 3>& s) const {
    uint64_t h = uint64_t(uint32_t(s[0])) * 0x9E3779B97F4A7C15ull;
    h ^= uint64_t(uint32_t(s[1])) * 0xC2B2AE3D27D4EB4Full + (h << 6) + (h >> 2);
    h ^= uint64_t(uint32_t(s[2])) * 0x165667B19E3779F9ull + (h << 6) + (h >> 2);
    return static_cast<size_t>(h);
  }
};

// Signed volume of a face subset about a reference point, plus the vector area
// (sum of n·A, zero for a closed surface). The volume of an open surface moves by
// (o' - o)·vectorArea / 3 when the reference moves, so it means something only when the
// vector area is small against the volume.
struct VolumeInfo {
  double volume = 0;
  Vec3d vectorArea = Vec3d::Zero();
  Aabb box;
};

VolumeInfo volumeOf(const Mesh& m, const std::vector<int>& faces) {
  VolumeInfo vi;
  for (int t : faces) {
    for (int k = 0; k < 3; ++k) vi.box.extend(m.corner(t, k));
  }
  if (faces.empty()) return vi;
  const Vec3d o = vi.box.center();
  for (int t : faces) {
    const Vec3d a = m.corner(t, 0) - o, b = m.corner(t, 1) - o, c = m.corner(t, 2) - o;
    vi.volume += a.dot(b.cross(c)) / 6.0;
    vi.vectorArea += 0.5 * (b - a).cross(c - a);
  }
  return vi;
}

// The sign of an (almost) closed surface's volume is meaningful: moving the reference anywhere
// in the box changes the volume by less than a tenth of itself.
bool volumeSignMeaningful(const VolumeInfo& vi) {
  const double shift = vi.vectorArea.norm() * vi.box.size().norm() / 3.0;
  return vi.volume != 0 && shift < 0.1 * std::abs(vi.volume);
}

std::string fmt(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

size_t countSelfIntersections(const Mesh& m, const std::vector<char>& degenerate) {
  using Box = CGAL::Box_intersection_d::Box_with_info_d<double, 3, int>;
  std::vector<Box> boxes;
  boxes.reserve(m.triangles.size());
  for (size_t t = 0; t < m.triangles.size(); ++t) {
    if (degenerate[t]) continue;
    CGAL::Bbox_3 b = toCgal(m.corner(t, 0)).bbox() + toCgal(m.corner(t, 1)).bbox() +
                     toCgal(m.corner(t, 2)).bbox();
    boxes.emplace_back(b, static_cast<int>(t));
  }
  size_t count = 0;
  auto callback = [&](const Box& a, const Box& b) {
    const auto& fa = m.triangles[a.info()];
    const auto& fb = m.triangles[b.info()];
    // Faces sharing a vertex touch there by construction; the contract counts only pairs
    // with no common vertex.
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        if (fa[i] == fb[j]) return;
      }
    }
    const Triangle ta(toCgal(m.vertices[fa[0]]), toCgal(m.vertices[fa[1]]),
                      toCgal(m.vertices[fa[2]]));
    const Triangle tb(toCgal(m.vertices[fb[0]]), toCgal(m.vertices[fb[1]]),
                      toCgal(m.vertices[fb[2]]));
    if (CGAL::do_intersect(ta, tb)) ++count;
  };
  CGAL::box_self_intersection_d(boxes.begin(), boxes.end(), callback);
  return count;
}

}  // namespace

bool MeshReport::valid() const {
  return triangles > 0 && closed() && inconsistentEdges == 0 && degenerateFaces == 0 &&
         duplicateFaces == 0 && selfIntersections == 0 && !insideOut;
}

std::vector<std::string> MeshReport::problems() const {
  std::vector<std::string> p;
  if (triangles == 0) p.push_back("mesh is empty: no triangles");
  if (boundaryEdges > 0) {
    p.push_back("mesh is open: " + std::to_string(boundaryEdges) + " boundary edges (holes)");
  }
  if (nonManifoldEdges > 0) {
    p.push_back("mesh is non-manifold: " + std::to_string(nonManifoldEdges) +
                " edges shared by more than two triangles");
  }
  if (inconsistentEdges > 0) {
    p.push_back("mesh orientation is inconsistent: " + std::to_string(inconsistentEdges) +
                " edges traversed the same way by both of their triangles (flipped faces)");
  }
  if (insideOut) {
    p.push_back("mesh is inside-out: faces are wound inward (signed volume " + fmt(volume) +
                " mm3)");
  }
  if (degenerateFaces > 0) {
    p.push_back("mesh has " + std::to_string(degenerateFaces) +
                " degenerate faces (zero area or repeated vertex)");
  }
  if (duplicateFaces > 0) {
    p.push_back("mesh has " + std::to_string(duplicateFaces) +
                " duplicate faces (same vertices as another face)");
  }
  if (selfIntersections > 0) {
    p.push_back("mesh self-intersects: " + std::to_string(selfIntersections) +
                " pairs of intersecting faces");
  }
  return p;
}

std::string MeshReport::summary() const {
  std::ostringstream s;
  s << "mesh: " << triangles << " triangles, " << vertices << " vertices, volume " << fmt(volume)
    << " mm3, area " << fmt(area) << " mm2\n";
  const auto p = problems();
  if (p.empty()) {
    s << "mesh is a valid closed solid (watertight, consistently oriented outward, no "
         "self-intersections)\n";
  }
  for (const auto& line : p) s << line << "\n";
  return s.str();
}

MeshReport checkMesh(const Mesh& mesh, const MeshCheckOptions& opts) {
  MeshReport r;
  r.triangles = mesh.triangles.size();
  r.vertices = mesh.vertices.size();
  for (const auto& f : mesh.triangles) {
    for (int k = 0; k < 3; ++k) {
      if (f[k] < 0 || static_cast<size_t>(f[k]) >= mesh.vertices.size()) {
        throw InternalError("checkMesh: triangle index out of range");
      }
    }
  }
  r.volume = mesh.volume();
  r.area = mesh.area();

  std::vector<char> degenerate(mesh.triangles.size(), 0);
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    degenerate[t] = isDegenerate(mesh, t);
    r.degenerateFaces += degenerate[t];
  }

  std::unordered_set<std::array<int, 3>, FaceHash> seen;
  seen.reserve(mesh.triangles.size());
  for (const auto& f : mesh.triangles) {
    if (!seen.insert(sortedFace(f)).second) ++r.duplicateFaces;
  }

  for (const auto& [key, e] : buildEdges(mesh, degenerate)) {
    if (e.count == 1)
      ++r.boundaryEdges;
    else if (e.count > 2)
      ++r.nonManifoldEdges;
    else if (e.forward != 1)
      ++r.inconsistentEdges;
  }

  if (r.nonManifoldEdges == 0 && r.inconsistentEdges == 0 && !mesh.triangles.empty()) {
    std::vector<int> all(mesh.triangles.size());
    std::iota(all.begin(), all.end(), 0);
    const VolumeInfo vi = volumeOf(mesh, all);
    // An open mesh counts as inside-out too when its holes are small enough for the volume's
    // sign to be meaningful (a part with a few missing facets, wound inward).
    r.insideOut = vi.volume < 0 && (r.boundaryEdges == 0 || volumeSignMeaningful(vi));
  }

  if (opts.selfIntersections) r.selfIntersections = countSelfIntersections(mesh, degenerate);
  return r;
}

namespace {

// Crossings of the ray p + t dir (t > 0) with one triangle (Moller-Trumbore). Used only to find
// how deeply a shell is nested in others; exact ties are irrelevant there.
bool rayCrosses(const Vec3d& p, const Vec3d& dir, const Vec3d& a, const Vec3d& b, const Vec3d& c) {
  const Vec3d e1 = b - a, e2 = c - a;
  const Vec3d h = dir.cross(e2);
  const double det = e1.dot(h);
  if (std::abs(det) < 1e-300) return false;
  const double inv = 1.0 / det;
  const Vec3d s = p - a;
  const double u = s.dot(h) * inv;
  if (u < 0 || u > 1) return false;
  const Vec3d q = s.cross(e1);
  const double v = dir.dot(q) * inv;
  if (v < 0 || u + v > 1) return false;
  return e2.dot(q) * inv > 0;
}

// A zero-area face (a, m, b) with m strictly inside ab often closes a T-junction crack: the face
// across ab has no vertex at m. Splitting that face at m keeps the geometry and makes the
// sliver redundant, so removing it leaves no hole.
void splitSliverNeighbours(Mesh& mesh, RepairResult& res) {
  std::vector<size_t> slivers;
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& f = mesh.triangles[t];
    if (f[0] != f[1] && f[1] != f[2] && f[0] != f[2] && isDegenerate(mesh, t)) slivers.push_back(t);
  }
  if (slivers.empty()) return;
  std::unordered_map<uint64_t, std::vector<int>> byEdge;
  auto addFace = [&](int t) {
    const auto& f = mesh.triangles[t];
    for (int k = 0; k < 3; ++k) byEdge[edgeKey(f[k], f[(k + 1) % 3])].push_back(t);
  };
  for (size_t t = 0; t < mesh.triangles.size(); ++t) addFace(static_cast<int>(t));
  auto has = [](const Eigen::Vector3i& f, int v) { return (f.array() == v).any(); };
  for (size_t s : slivers) {
    const auto f = mesh.triangles[s];
    int k = 0;  // corner opposite the longest edge: the middle vertex
    double longest = -1;
    for (int i = 0; i < 3; ++i) {
      const double l =
          (mesh.vertices[f[(i + 1) % 3]] - mesh.vertices[f[(i + 2) % 3]]).squaredNorm();
      if (l > longest) longest = l, k = i;
    }
    const int m = f[k], p = f[(k + 1) % 3], q = f[(k + 2) % 3];
    if (mesh.vertices[m] == mesh.vertices[p] || mesh.vertices[m] == mesh.vertices[q]) continue;
    int across = -1, found = 0;
    for (int g : byEdge[edgeKey(p, q)]) {
      const auto& h = mesh.triangles[g];
      if (static_cast<size_t>(g) == s || !has(h, p) || !has(h, q) || has(h, m)) continue;
      if (isDegenerate(mesh, g)) continue;
      across = g;
      ++found;
    }
    if (found != 1) continue;
    // Rotate the face across to (u, v, x) with {u, v} = {p, q}, keeping its winding.
    Eigen::Vector3i h = mesh.triangles[across];
    while (h[2] == p || h[2] == q) h = Eigen::Vector3i(h[1], h[2], h[0]);
    const int u = h[0], v = h[1], x = h[2];
    mesh.triangles[across] = Eigen::Vector3i(u, m, x);
    mesh.triangles.emplace_back(m, v, x);
    addFace(across);
    addFace(static_cast<int>(mesh.triangles.size()) - 1);
    ++res.splitFaces;
  }
}

}  // namespace

RepairResult repairMesh(Mesh& mesh) {
  RepairResult res;
  splitSliverNeighbours(mesh, res);
  // 1. Degenerate and duplicate faces.
  std::vector<Eigen::Vector3i> kept;
  kept.reserve(mesh.triangles.size());
  std::unordered_set<std::array<int, 3>, FaceHash> seen;
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    if (isDegenerate(mesh, t)) {
      ++res.removedDegenerate;
      continue;
    }
    if (!seen.insert(sortedFace(mesh.triangles[t])).second) {
      ++res.removedDuplicates;
      continue;
    }
    kept.push_back(mesh.triangles[t]);
  }
  mesh.triangles = std::move(kept);
  const size_t nf = mesh.triangles.size();
  if (nf == 0) return res;

  // 2. Consistent orientation per component: breadth-first over manifold edges, flipping a
  // neighbour that traverses the shared edge the same way. Non-manifold edges do not connect
  // (which side to follow is ambiguous there).
  const auto edges = buildEdges(mesh, {});  // degenerate faces are gone
  std::vector<std::vector<int>> adj(nf);
  for (const auto& [key, e] : edges) {
    if (e.count == 2) {
      adj[e.face0].push_back(e.face1);
      adj[e.face1].push_back(e.face0);
    }
  }
  auto traverses = [&](int face, int a, int b) {
    const auto& f = mesh.triangles[face];
    for (int k = 0; k < 3; ++k) {
      if (f[k] == a && f[(k + 1) % 3] == b) return true;
    }
    return false;
  };
  auto sharedEdge = [&](int f0, int f1, int& a, int& b) {
    const auto& f = mesh.triangles[f0];
    const auto& g = mesh.triangles[f1];
    for (int k = 0; k < 3; ++k) {
      const int x = f[k], y = f[(k + 1) % 3];
      if ((g.array() == x).any() && (g.array() == y).any()) {
        a = x;
        b = y;
        return true;
      }
    }
    return false;
  };
  std::vector<int> comp(nf, -1);
  std::vector<char> flip(nf, 0);
  std::vector<std::vector<int>> comps;
  for (size_t seed = 0; seed < nf; ++seed) {
    if (comp[seed] >= 0) continue;
    const int c = static_cast<int>(comps.size());
    comps.emplace_back();
    std::vector<int> queue{static_cast<int>(seed)};
    comp[seed] = c;
    for (size_t qi = 0; qi < queue.size(); ++qi) {
      const int f = queue[qi];
      comps[c].push_back(f);
      for (int g : adj[f]) {
        if (comp[g] >= 0) continue;
        int a, b;
        if (!sharedEdge(f, g, a, b)) continue;
        // As oriented after flipping, f traverses a->b iff !flip[f]; g must traverse b->a.
        const bool fForward = !flip[f];
        const bool gSame = traverses(g, a, b);
        flip[g] = (gSame == fForward);
        comp[g] = c;
        queue.push_back(g);
      }
    }
  }
  for (size_t t = 0; t < nf; ++t) {
    if (flip[t]) std::swap(mesh.triangles[t][1], mesh.triangles[t][2]);
  }

  // 3. Outward: a shell nested in an odd number of other closed shells bounds a cavity and must
  // face inward (negative volume); any other shell must have positive volume.
  std::vector<VolumeInfo> info(comps.size());
  std::vector<char> meaningful(comps.size());
  for (size_t c = 0; c < comps.size(); ++c) {
    info[c] = volumeOf(mesh, comps[c]);
    meaningful[c] = volumeSignMeaningful(info[c]);
  }
  const Vec3d dir = Vec3d(0.5773502691896257, 0.5773502691896258, 0.5773502691896259) +
                    Vec3d(1.234e-3, -2.345e-3, 0.987e-3);
  std::vector<char> compFlip(comps.size(), 0);
  for (size_t c = 0; c < comps.size(); ++c) {
    if (!meaningful[c]) continue;
    // Probe from the centroid of the component's largest face.
    int best = comps[c][0];
    double bestArea = -1;
    for (int t : comps[c]) {
      const double a = (mesh.corner(t, 1) - mesh.corner(t, 0))
                           .cross(mesh.corner(t, 2) - mesh.corner(t, 0))
                           .squaredNorm();
      if (a > bestArea) bestArea = a, best = t;
    }
    const Vec3d p = (mesh.corner(best, 0) + mesh.corner(best, 1) + mesh.corner(best, 2)) / 3.0;
    int depth = 0;
    for (size_t o = 0; o < comps.size(); ++o) {
      if (o == c || !meaningful[o] || !info[o].box.contains(p)) continue;
      int crossings = 0;
      for (int t : comps[o]) {
        crossings += rayCrosses(p, dir, mesh.corner(t, 0), mesh.corner(t, 1), mesh.corner(t, 2));
      }
      depth += crossings & 1;
    }
    const bool wantPositive = (depth % 2) == 0;
    compFlip[c] = (info[c].volume > 0) != wantPositive;
  }
  size_t netFlipped = 0;
  for (size_t t = 0; t < nf; ++t) {
    if (compFlip[comp[t]]) std::swap(mesh.triangles[t][1], mesh.triangles[t][2]);
    if (flip[t] != compFlip[comp[t]]) ++netFlipped;
  }
  res.flippedFaces = netFlipped;
  res.reversedWhole = netFlipped == nf;
  return res;
}

void checkPartFitsTool(const Aabb& partBox, double toolDiameter, const std::string& where) {
  if (partBox.empty()) return;
  const Vec3d size = partBox.size();
  if (std::max(size.x(), size.y()) >= toolDiameter) return;
  char msg[256];
  std::snprintf(msg, sizeof msg,
                "part is %.4g x %.4g mm in XY, smaller than the finishing tool (D %.4g mm): nothing "
                "of its shape can be cut; is it modelled in inches? meshes are read as mm (scale "
                "it by 25.4)",
                size.x(), size.y(), toolDiameter);
  throw InputError(msg, where);
}

}  // namespace voxcam
