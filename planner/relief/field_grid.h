#pragma once
// The fine height grid the inverse offset runs on: the B-spline surface sampled on a regular grid
// (section IV.A works on grid points; sampling once makes the CL search a stencil max instead of
// surface evaluations). Axis v is Y on the flat and the arc length s = H − Y on the cylinder.
// The first and last samples lie on the image's edges (pixel_footprint.h): [x0, xEnd()] ×
// [v0, vEnd()] is the nominal span [0, W] × [0, H], which the CL points keep to and the part spans.
#include <vector>

#include "core/height_map.h"
#include "planner/relief/bspline_surface.h"

namespace voxcam::relief {

struct FieldGrid {
  double x0 = 0, v0 = 0;  // mm, sample (0, 0)
  double sx = 1, sv = 1;  // mm between samples
  int nx = 0, nv = 0;
  bool periodicV = false;  // full wrap: sample nv is sample 0 again (period nv·sv)
  std::vector<float> z;    // nx·nv, i fastest; heights (≤ 0 below the top surface)
  float at(int i, int j) const { return z[size_t(i) + size_t(nx) * size_t(j)]; }
  float& at(int i, int j) { return z[size_t(i) + size_t(nx) * size_t(j)]; }
  double x(int i) const { return x0 + i * sx; }
  double v(int j) const { return v0 + j * sv; }
  double xEnd() const { return x(nx - 1); }
  double vEnd() const { return periodicV ? v0 + nv * sv : v(nv - 1); }
  // Bilinear; clamped to the grid (wrapped along v when periodic).
  double sample(double x, double v) const;
  float minZ() const;
  float maxZ() const;
};

// Flat: spacing ≈ `spacing` on each axis with the samples spanning [0, W] and [0, H] exactly (the
// cells are square to the rounding of W and H to whole cells); values clamped to [lo, hi] (the
// B-spline may overshoot the data at steps).
FieldGrid flatField(const BSplineSurface& s, double spacing, double lo, double hi);
// Cylinder: v = arc length s ∈ [0, H] (y = H − s); periodic: nv samples over exactly H.
FieldGrid cylinderField(const BSplineSurface& s, double spacing, bool periodic, double lo,
                        double hi);
// The flat field as a HeightMap (square spacing) for the planner's drop-cutter machinery.
HeightMap toHeightMap(const FieldGrid& f);

}  // namespace voxcam::relief
