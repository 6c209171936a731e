#pragma once
// Generated closed meshes for tests and benchmarks: spheres, boxes and height-field solids
// (z = f(x, y) on top of a flat-bottomed block), with the analytic truth kept alongside.
#include <functional>

#include "core/mesh.h"

namespace voxcam::planner {

// UV sphere, outward, closed (poles as single vertices). rings ≥ 3, segments ≥ 3.
Mesh sphereMesh(const Vec3d& centre, double radius, int rings, int segments);
// Axis-aligned box, 12 triangles, outward.
Mesh boxMesh(const Aabb& box);
// Solid bounded by z = f(x, y) above [x0,x1]×[y0,y1] (n×m cells, two triangles each) and the plane
// z = zBottom below, with vertical side walls. f must stay above zBottom.
Mesh heightFieldMesh(const std::function<double(double, double)>& f, double x0, double x1,
                     double y0, double y1, int n, int m, double zBottom);

}  // namespace voxcam::planner
