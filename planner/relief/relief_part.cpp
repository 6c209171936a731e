#include "planner/relief/relief_part.h"

#include <cmath>

#include "core/errors.h"
#include "planner/relief/cylinder_mesh.h"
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
  // The same vertices the exact wrap's ball drop protects (cylinder_mesh.h).
  return cylinderSurfaceMesh(cylinderSurface(f, R, maxTriangles));
}

}  // namespace voxcam::relief
