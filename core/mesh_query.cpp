#include "core/mesh_query.h"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <vector>

#include "core/errors.h"

namespace voxcam {

namespace {
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Vector = K::Vector_3;
using Triangle = K::Triangle_3;
using Ray = K::Ray_3;
using Iterator = std::vector<Triangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<K, Iterator>;
using Traits = CGAL::AABB_traits<K, Primitive>;
using Tree = CGAL::AABB_tree<Traits>;

Point toCgal(const Vec3d& p) { return Point(p.x(), p.y(), p.z()); }
Vec3d fromCgal(const Point& p) { return Vec3d(p.x(), p.y(), p.z()); }

// Three fixed, mutually far-apart directions with irrational-looking components: a ray through
// an edge or vertex (which may count twice) is unlikely for one and practically impossible for
// two of them at once, so the majority of three parities is robust.
const Vector kDirs[3] = {Vector(0.5477225575051661, 0.7302967433402214, 0.4082482904638630),
                         Vector(-0.6681531047810609, 0.2672612419124244, 0.6948792289723034),
                         Vector(0.1543033499620919, -0.7715167498104596, 0.6172133998483676)};
}  // namespace

struct MeshQuery::Impl {
  std::vector<Triangle> triangles;
  Tree tree;
};

MeshQuery::MeshQuery(const Mesh& mesh) : impl_(std::make_unique<Impl>()) {
  impl_->triangles.reserve(mesh.triangles.size());
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    Triangle tri(toCgal(mesh.corner(t, 0)), toCgal(mesh.corner(t, 1)), toCgal(mesh.corner(t, 2)));
    if (tri.is_degenerate()) continue;  // no area: contributes neither distance nor crossings
    impl_->triangles.push_back(tri);
  }
  if (impl_->triangles.empty())
    throw InputError("mesh query needs a mesh with non-degenerate triangles");
  impl_->tree.insert(impl_->triangles.cbegin(), impl_->triangles.cend());
  // Build the tree and the distance KD-tree now: both are otherwise built lazily by the first
  // query, which would race between threads.
  impl_->tree.build();
  impl_->tree.accelerate_distance_queries();
}

MeshQuery::~MeshQuery() = default;
MeshQuery::MeshQuery(MeshQuery&&) noexcept = default;
MeshQuery& MeshQuery::operator=(MeshQuery&&) noexcept = default;

double MeshQuery::unsignedDistance(const Vec3d& p) const {
  return std::sqrt(CGAL::to_double(impl_->tree.squared_distance(toCgal(p))));
}

Vec3d MeshQuery::closestPoint(const Vec3d& p) const {
  return fromCgal(impl_->tree.closest_point(toCgal(p)));
}

bool MeshQuery::inside(const Vec3d& p) const {
  const Point q = toCgal(p);
  int votes = 0;
  for (int i = 0; i < 3; ++i) {
    const size_t n = impl_->tree.number_of_intersected_primitives(Ray(q, kDirs[i]));
    votes += static_cast<int>(n & 1);
    if (votes == 2 || (votes == 0 && i == 1)) break;  // majority already decided
  }
  return votes >= 2;
}

double MeshQuery::signedDistance(const Vec3d& p) const {
  const double d = unsignedDistance(p);
  return inside(p) ? -d : d;
}

double MeshQuery::rayHit(const Vec3d& o, const Vec3d& d) const {
  const double len = d.norm();
  if (!(len > 0) || !o.allFinite() || !d.allFinite()) return kInf;
  const Ray ray(toCgal(o), Vector(d.x(), d.y(), d.z()));
  const auto hit = impl_->tree.first_intersection(ray);
  if (!hit) return kInf;
  const auto& obj = hit->first;
  if (const Point* pt = boost::get<Point>(&obj)) return (fromCgal(*pt) - o).norm() / len;
  if (const K::Segment_3* s = boost::get<K::Segment_3>(&obj)) {
    // Ray lying in a triangle's plane: the nearer end of the overlap.
    const double t0 = (fromCgal(s->source()) - o).norm(), t1 = (fromCgal(s->target()) - o).norm();
    return std::min(t0, t1) / len;
  }
  return kInf;
}

}  // namespace voxcam
