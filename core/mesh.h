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

// Loads a mesh file (format from the extension, else the content): all triangles of all parts
// (polygon faces triangulated with triangulatePolygon, points and lines dropped), node
// transforms applied, then welded with mergeVertices(opts.mergeTolerance).
// Units: coordinates are taken as millimetres times opts.scale. loadMesh never guesses inches
// from the size of the part, and a 3MF `unit` attribute is not applied: an inch file needs an
// explicit scale of 25.4. Throws InputError naming the file for a missing/unreadable, empty,
// garbage or truncated file (a binary STL shorter than its declared triangle count), a file
// with no triangles, and non-finite (NaN/Inf) coordinates.
Mesh loadMesh(const std::string& path, const MeshLoadOptions& opts = {});

// Splits one planar polygon (corners in order, counter-clockwise = outward) into triangles that
// keep its winding, appending corner-index triples (0..n-1) to out: ear clipping on the polygon
// projected on its plane, so non-convex faces are right. Fewer than 3 corners: nothing; a
// degenerate (zero-area or self-intersecting) polygon, or one of more than 512 corners: a fan.
void triangulatePolygon(const std::vector<Vec3d>& corners, std::vector<Eigen::Vector3i>& out);

// Writes binary STL (through a temporary name, renamed on success).
void saveStl(const Mesh& mesh, const std::string& path);

// Welds vertices closer than tol (grid hashing; tol <= 0 welds exact duplicates only) and
// drops unused ones; returns how many vertices were removed.
size_t mergeVertices(Mesh& mesh, double tol);

}  // namespace voxcam
