#pragma once
// Exact queries on a closed mesh through a CGAL AABB tree: the reference that voxel results are
// tested against. Thread-safe for concurrent queries after construction (the tree and its
// distance KD-tree are built in the constructor). Zero-area triangles are ignored; the
// triangles are copied, so the query does not keep a reference to the mesh. Units: mm.
#include <memory>

#include "core/mesh.h"

namespace voxcam {

class MeshQuery {
 public:
  explicit MeshQuery(const Mesh& mesh);  // throws InputError when no triangle has area
  ~MeshQuery();
  MeshQuery(MeshQuery&&) noexcept;
  MeshQuery& operator=(MeshQuery&&) noexcept;

  double unsignedDistance(const Vec3d& p) const;
  Vec3d closestPoint(const Vec3d& p) const;
  // Majority of the ray-crossing parities along three fixed skew directions: one ray through an
  // edge or vertex (counted twice) cannot flip the answer. Meaningful on a closed mesh only.
  bool inside(const Vec3d& p) const;
  double signedDistance(const Vec3d& p) const;  // < 0 inside
  // First hit of the ray o + t d (t >= 0); returns t or +inf.
  double rayHit(const Vec3d& o, const Vec3d& d) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace voxcam
