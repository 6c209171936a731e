#pragma once
// The target part for `voxcam verify` (--part-out): the relief solid as a closed, outward mesh
// spanning exactly the image (pixel_footprint.h). Flat: a block over [0, W] × [0, H] under the
// relief surface down to zBottom. Cylinder: a solid of revolution about X from x = 0 to W whose
// radius is R + z(x, s) over the image's arc A ∈ [0, H/R] and R elsewhere, with radial walls at
// A = 0 and A = H/R and end caps. The
// surface is the same fine grid the CL points come from (coarsened by a stride when it would
// exceed maxTriangles), so the verification compares against what was planned.
#include "core/mesh.h"
#include "planner/relief/field_grid.h"

namespace voxcam::relief {

Mesh flatPartMesh(const FieldGrid& f, double zBottom, size_t maxTriangles = 8'000'000);
Mesh cylinderPartMesh(const FieldGrid& f, double R, size_t maxTriangles = 8'000'000);

}  // namespace voxcam::relief
