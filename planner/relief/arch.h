#pragma once
// The paper's conic elliptic arch (section III.A, eq. 1) as an optional base surface: an ellipse of
// semi-axes a (along X, centred at W/2) and b (vertical), top at Z = 0, extruded along Y. The
// points of the ellipse come from eq. 1's incremental rotation by δθ,
//   x_{i+1} = x_i cos δθ − (a/b) y_i sin δθ,   y_{i+1} = (b/a) x_i sin δθ + y_i cos δθ,
// and each pixel's height is laid along the arch's outward normal at the pixel's X (the relief
// superimposed on the arch), then resampled onto the regular pixel columns (upper envelope).
#include <string>
#include <vector>

#include "core/math.h"
#include "planner/relief/heights.h"

namespace voxcam::relief {

struct ArchSpec {
  double a = 0, b = 0;   // mm, semi-axes
  double stepDeg = 0.5;  // δθ of eq. 1, degrees
};

// "ellipse:a,b[,stepDeg]". Throws UsageError (--arch).
ArchSpec parseArch(const std::string& s);
// n + 1 points of eq. 1 from (a, 0): point i lies at (a cos iδθ, b sin iδθ).
std::vector<Vec2d> ellipsePoints(double a, double b, double stepRad, int n);
// The grid laid on the arch (a ≥ W/2 is required: UsageError otherwise). Heights become the
// arch height plus the relief along the normal.
ReliefGrid applyArch(const ReliefGrid& g, const ArchSpec& arch);
// The arch's height at x (mm, ≤ 0) for the grid's width, without relief.
double archHeight(const ArchSpec& arch, double width, double x);

}  // namespace voxcam::relief
