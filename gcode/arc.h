#pragma once
// Arc geometry shared by the interpreter, the posts, the cycle-time estimator and the simulator:
// plane axes and sense, signed sweep, radius, length and linearisation by a chord tolerance.
// Conventions (LinuxCNC ARC_FEED): the plane's axes (u, v, n) are XY: (X, Y, Z), ZX: (Z, X, Y),
// YZ: (Y, Z, X) — a right-handed triple in each case, so ccw (G3) is a positive rotation about +n
// in the (u, v) coordinates and cw (G2) a negative one. `Move::center` holds the centre in X, Y, Z
// order; only its u and v coordinates matter (the n coordinate is the start's).
#include <vector>

#include "gcode/move.h"

namespace voxcam::gcode {

// Indices into (x, y, z) of a plane's first axis u, second axis v and normal n.
struct PlaneAxes {
  int u, v, n;
};
PlaneAxes planeAxes(Plane p);

// +1 for a ccw (G3) arc, -1 for cw (G2): the sign of the rotation about the plane normal.
inline double arcSense(const Move& arc) { return arc.cw ? -1.0 : 1.0; }

// Signed swept angle in radians, ccw > 0, including `turns` extra full turns. Start == end in the
// plane (within 1e-9 mm) is a full circle, as LinuxCNC does (|sweep| in (0, 2π] per turn).
double arcSweep(const Move& arc);

// In-plane distance from the centre to the start (mm). The end's radius may differ slightly (a
// program's rounding): linearizeArc then blends the radius linearly along the sweep (a spiral, as
// LinuxCNC's motion does), so the last point is exactly `to`.
double arcRadius(const Move& arc);

// Path length of the tool tip (mm): the helix length sqrt((sweep·r̄)² + Δn²), r̄ the mean of the
// start and end radii. A (degrees) does not contribute.
double arcLength(const Move& arc);

// The point at parameter t in [0, 1] along the arc (t = 0 start, t = 1 exactly `to`); the normal
// coordinate and A are interpolated linearly in t.
Vec4d arcPointAt(const Move& arc, double t);

// Number of equal-angle chords whose sagitta stays within chordTol (mm):
// n = ceil(|sweep| / (2·acos(1 − tol/r))), at least 1, and at least 3 per full turn so a circle
// never degenerates. Throws UsageError when chordTol <= 0, ResourceError above 10^7 segments.
int arcSegmentCount(const Move& arc, double chordTol);

// The arc as chord end points: the points after the start, up to and including `to` (exactly).
// Throws as arcSegmentCount.
std::vector<Vec4d> linearizeArc(const Move& arc, double chordTol);

}  // namespace voxcam::gcode
