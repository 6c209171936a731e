#pragma once
// The stock beyond the image's span (pixel_footprint.h) as a floor under the tool tip: outside the
// span the stock stays at the blank surface, so no pose may reach into it. h is the cutter's
// profile (Cutter::heightAt, its height above the tip at lateral distance l). Exact for convex
// profiles (h′ nondecreasing: every preset); for another profile the flat floor still is, the
// cylinder's floor and the per-move dips are then as good as a sampled search finds them.
//   Flat: beyond the rectangle [0, W] × [0, H] the top Z = 0 stays. A tool whose axis is d inside
//     the nearest edge touches it first at lateral distance d: tip ≥ −h(d) (no bound for d > its
//     radius; d ≤ 0, over the stock: tip ≥ 0).
//   Cylinder (partial wrap, tool axis through the cylinder's axis): beyond the arc [0, H/R] the
//     solid of radius R stays. For a tool turned δ from an edge ray (the plane through the axis at
//     A = 0 or A = H/R) the stock's points nearest the tool lie on that plane at the tool's x: a
//     point at radius ρ there is ρ·cos δ along the tool axis and ρ·sin δ off it, so
//     tip ≥ e(δ) = max over ρ ∈ [0, R] of ρ cos δ − h(ρ sin δ). For small δ the maximum is the
//     plane's outer edge ρ = R (the "corner", e = R cos δ − h(R sin δ), concave in δ), beyond a
//     switch angle δ* it lies inside the plane (e convex in δ): a straight move can only dip under
//     e on its corner stretch, where one golden-section search finds the worst point.
// Beyond x ∈ [0, W] the cylinder's blank (cyl:0,W,R) has no stock: no bound there.
#include "core/cutter.h"

namespace voxcam::relief {

// Lowest tip height on the flat for a tool whose axis is d mm inside the span's nearest edge
// (d ≤ 0: over the stock beyond); −inf when d exceeds the cutter's radius.
double flatEdgeFloor(const Cutter& c, double d);
// Largest amount by which the straight move from (da, za) to (db, zb) (d: distance inside the
// nearest edge, linear along the move; z: tip height) dips below flatEdgeFloor; −inf when the
// move stays out of reach of the edge; a value ≤ 0 says only that it does not dip. Split a move at
// any kink of d first (the span's midlines).
double flatEdgeViolation(const Cutter& c, double da, double za, double db, double zb);

class CylinderEdge {
 public:
  // Throws InternalError for R ≤ 0.
  CylinderEdge(const Cutter& c, double R);
  // e(δ): lowest tip distance from the axis for the tool turned δ rad away from the edge ray
  // into the image (δ ≤ 0: over the stock beyond, R).
  double floor(double delta) const;
  // Largest amount by which the joint-space move from (δa, Za) to (δb, Zb) (δ and Z linear along
  // it) dips below floor(δ) (≤ 0: it does not, the value then only a bound).
  double violation(double da, double za, double db, double zb) const;

 private:
  double corner(double delta) const;  // R cos δ − h(R sin δ), the plane's outer edge
  Cutter c_;
  double R_ = 0;
  double cornerEnd_ = 0;  // δ*: the corner decides the floor for δ ≤ δ*
};

}  // namespace voxcam::relief
