#pragma once
// CL points on the cylinder (4-axis, A about X; tool axis through the cylinder's axis). The field
// is the relief unrolled: v = arc length s at radius R, surface radius ρ = R + z(x, s); outside
// [0, H] along s (a partial wrap) the surface is the blank's radius R; outside [0, W] along x there
// is no material. The tip position is (x, A = s/R, Z = tip distance from the axis).
//   Paper: the flat inverse offset on the unrolled field, Z = R + z_flat (A = y/R, Z = R + height):
//     the footprint is taken flat, so on a steep relief with small R it gouges.
//   Exact: in the cylinder's frame a surface point at (x', φ) with radius ρ lies, seen from a tool
//     at (x, A), at lateral distance √((x' − x)² + (ρ sin Δφ)²) from the tool axis and at height
//     ρ cos Δφ along it (Δφ = φ − A), so the tip radius is the largest ρ cos Δφ − heightAt(lateral)
//     over all surface samples under the footprint: no sample lies inside the tool.
// Both: beyond a partial wrap's arc [0, H/R] the blank's radius R stays; no CL point and no move
// between two of them reaches into it (span_edge.h, exact in the cylinder's frame in either mode).
#include <vector>

#include "core/cutter.h"
#include "planner/relief/cylinder_mesh.h"
#include "planner/relief/field_grid.h"
#include "planner/relief/flat_cl.h"

namespace voxcam::relief {

enum class WrapMode { Paper, Exact };

// WrapMode from "paper" | "exact"; throws UsageError (--wrap).
WrapMode parseWrap(const std::string& s);

// Tip distance from the axis for a tool at (x, s) (s = R·A). shrink > 0: with the profile
// h(max(0, r − shrink)) out to radius + shrink, a bound for any pose within `shrink` of (x, s)
// (used to guard straight moves across jumps, as flat_cl.cpp).
double cylinderTipRadius(const FieldGrid& f, double R, const Cutter& cutter, double x, double s,
                         WrapMode mode, double shrink = 0);

// Dense CL passes (x, s, Z) along U (x, at constant s) or V (s, at constant x); on a periodic field
// V passes run over the full turn (first point repeated at s = 2πR).
// Exact mode with a ball: the tip comes from `drop` (the exact ball drop onto the --part-out mesh,
// cylinder_mesh.h; built here when null) and the moves are refined afterwards by
// refineCylinderPass, so the jump guard below is left out.
std::vector<std::vector<Vec3d>> cylinderClPasses(const FieldGrid& f, double R, const Cutter& cutter,
                                                 const PassOptions& o, WrapMode mode,
                                                 const CylinderBallDrop* drop = nullptr);
// Whether exact mode uses the mesh drop for this cutter (ball cutters; others use the samples).
bool usesMeshDrop(const Cutter& cutter, WrapMode mode);

}  // namespace voxcam::relief
