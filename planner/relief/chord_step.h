#pragma once
// Step length along a pass by chord deviation (paper section IV.B, eq. 5 and 6): on a stretch of
// curvature radius ρ a chord whose ends' normals differ by 2θ deviates δ = ρ(1 − cos θ) from the
// curve, on convex and concave stretches alike; the step keeps δ ≤ tol, so flat stretches get few
// points and curved ones many.
//
// selectChordPoints applies the rule to the dense CL curve of a pass exactly rather than through
// an estimate of ρ: it keeps the fewest points (greedily) such that every dropped CL point is
// within tol/2 of the chord, then lifts kept points where a chord passes below a dropped point (a
// convex stretch) by that amount (≤ tol/2). Lifting only raises chords, so the tool never goes
// below any CL point (gouge-free as the CL points are) and stays within tol above the CL curve.
// On an arc of radius ρ the kept points are chordStepLength(ρ, tol/2) apart.
#include <vector>

#include "core/math.h"

namespace voxcam::relief {

// δ = ρ(1 − cos θ).
double chordDeviation(double rho, double theta);
// θ = ½ acos(n1 · n2) for unit normals at the chord's ends.
double chordHalfAngle(const Vec3d& n1, const Vec3d& n2);
// The chord length 2ρ sin θ at which δ = tol (2ρ when tol ≥ ρ). Throws InputError for ρ ≤ 0 or tol
// ≤ 0.
double chordStepLength(double rho, double tol);

// pass: points (x, v, height) in order along x (axis 0) or v (axis 1); returns the kept points,
// first and last always kept, at most maxRun samples apart.
std::vector<Vec3d> selectChordPoints(const std::vector<Vec3d>& pass, int axis, double tol,
                                     int maxRun = 4096);

}  // namespace voxcam::relief
