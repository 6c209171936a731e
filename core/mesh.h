#pragma once
// Triangle mesh: the part and mesh blanks. Loaded through assimp (STL ASCII/binary, OBJ, PLY,
// 3MF), vertices merged, millimetres. Checks and repair live in mesh_check.h, exact queries in
// mesh_query.h.
#include <string>
#include <vector>

#include "core/math.h"

namespace voxcam {

struct Mesh {
  std::vector<Vec3d> vertices;
  std::vector<Eigen::Vector3i> triangles;  // indices into vertices, counter-clockwise = outward

  size_t size() const { return triangles.size(); }
  Aabb bounds() const;
  double area() const;
  double volume() const;  // signed (divergence theorem): > 0 for an outward-oriented closed mesh
  Vec3d corner(size_t tri, int k) const { return vertices[triangles[tri][k]]; }
};

struct MeshLoadOptions {
  double mergeTolerance = 1e-6;  // mm; vertices closer than this are welded
  double scale = 1.0;            // applied after loading (e.g. 25.4 for inch files)
};

// Loads a mesh file. Throws InputError naming the file for unreadable/garbage/empty input and
// for non-finite coordinates.
Mesh loadMesh(const std::string& path, const MeshLoadOptions& opts = {});

// Writes binary STL (through a temporary name, renamed on success).
void saveStl(const Mesh& mesh, const std::string& path);

// Welds vertices closer than tol and drops unused ones; returns the number merged.
size_t mergeVertices(Mesh& mesh, double tol);

}  // namespace voxcam
