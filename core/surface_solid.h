#pragma once
// Open-surface parts (a height field exported without sides or bottom, as CAD users often do):
// the part is the solid below the surface. voxcam's measurement needs a closed solid, so the
// surface is closed by vertical walls down from its boundary and a bottom that copies its
// triangles at a given height; where the bottom lies on the blank's bottom and the walls on its
// sides (a surface that spans the stock), those faces coincide with the blank and measure zero.
#include <string>

#include "core/mesh.h"

namespace voxcam {

// Whether `surface` is an open mesh single-valued in Z: every edge used by one or two triangles
// (consistently wound), at least one boundary edge, every triangle facing strictly up once the
// whole mesh is oriented up (its normals may all face down: it is then flipped; a vertical or
// down-facing one fails), and no two triangles over one point of the XY plane (sampled on a
// grid of ~4M cells). On false, `why` (optional) says what failed.
bool isHeightFieldSurface(const Mesh& surface, std::string* why = nullptr);

// The closed, outward-oriented solid below `surface` down to z = bottomZ (below every vertex).
// Throws InputError (naming `where`) when the surface is not a height field or bottomZ is not
// below it.
Mesh solidBelowSurface(const Mesh& surface, double bottomZ, const std::string& where);

// The solid below `surface` for a job on `blank` (a BLANK string; empty, "auto" or a non-box
// blank: none known): its bottom on the box blank's bottom where that lies below the surface, so
// those faces coincide with the blank, else 1 mm below the surface (a surface reaching below the
// blank is a misfit the measurement shows). Throws InputError as solidBelowSurface.
Mesh solidBelowSurfaceOnBlank(const Mesh& surface, const std::string& blank,
                              const std::string& where);

}  // namespace voxcam
