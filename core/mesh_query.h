#pragma once
// Exact queries on a closed mesh through a CGAL AABB tree: the reference that voxel results are
// tested against. Thread-safe for concurrent queries after construction.
#include <memory>

#include "core/mesh.h"

namespace voxcam {

class MeshQuery {
 public:
  explicit MeshQuery(const Mesh& mesh);  // the mesh must outlive the query
  ~MeshQuery();
  MeshQuery(MeshQuery&&) noexcept;
  MeshQuery& operator=(MeshQuery&&) noexcept;

  double unsignedDistance(const Vec3d& p) const;
  Vec3d closestPoint(const Vec3d& p) const;
  bool inside(const Vec3d& p) const;           // robust (ray parity with random directions)
  double signedDistance(const Vec3d& p) const;  // < 0 inside
  // First hit of the ray o + t d (t >= 0); returns t or +inf.
  double rayHit(const Vec3d& o, const Vec3d& d) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace voxcam
