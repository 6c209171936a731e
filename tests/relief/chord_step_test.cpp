// Step length by chord deviation (section IV.B, eq. 5/6): the formula, the step it gives on arcs,
// more points where the curvature is high, and the selection never cutting below a CL point.
#include "planner/relief/chord_step.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/errors.h"

using namespace voxcam;
using namespace voxcam::relief;

namespace {

// Samples of a circle of radius rho (convex: a hump, or concave: a valley) along x, step h.
std::vector<Vec3d> arc(double rho, bool convex, double x0, double x1, double h) {
  std::vector<Vec3d> p;
  for (double x = x0; x <= x1 + 1e-12; x += h) {
    const double dz = rho - std::sqrt(rho * rho - x * x);
    p.emplace_back(x, 0, convex ? -dz : dz);
  }
  return p;
}

// Largest amount any input point lies above (gouge) / below (excess) the polyline `kept`.
void deviation(const std::vector<Vec3d>& in, const std::vector<Vec3d>& kept, double& above,
               double& below) {
  above = below = 0;
  size_t s = 0;
  for (const auto& q : in) {
    while (s + 2 < kept.size() && kept[s + 1].x() < q.x()) ++s;
    const double f = (q.x() - kept[s].x()) / (kept[s + 1].x() - kept[s].x());
    const double chord = kept[s].z() + f * (kept[s + 1].z() - kept[s].z());
    above = std::max(above, q.z() - chord);
    below = std::max(below, chord - q.z());
  }
}

}  // namespace

TEST(ChordStep, PaperFormula) {
  EXPECT_NEAR(chordDeviation(10, 0.1), 10 * (1 - std::cos(0.1)), 1e-15);
  const Vec3d n1(0, 0, 1), n2 = Vec3d(std::sin(0.2), 0, std::cos(0.2));
  EXPECT_NEAR(chordHalfAngle(n1, n2), 0.1, 1e-12);
  // The step for δ = tol: the chord of half-angle θ, cos θ = 1 − tol/ρ; ≈ √(8ρ·tol) for small tol.
  const double L = chordStepLength(10, 0.005);
  EXPECT_NEAR(chordDeviation(10, std::asin(L / 20)), 0.005, 1e-12);
  EXPECT_NEAR(L, std::sqrt(8 * 10 * 0.005), 1e-3);
  EXPECT_GT(chordStepLength(50, 0.005), chordStepLength(5, 0.005));
  EXPECT_THROW(chordStepLength(0, 0.01), InputError);
}

TEST(ChordStep, StepOnAnArcFollowsTheFormula) {
  const double h = 0.002, tol = 0.01;
  for (bool convex : {true, false}) {
    for (double rho : {2.0, 8.0}) {
      const auto in = arc(rho, convex, -1.5, 1.5, h);
      const auto out = selectChordPoints(in, 0, tol);
      // Interior steps are the chord for δ = tol/2 within a sample or two. δ is measured along Z
      // (the tool axis): where the arc has slope angle α that is δ·cos α normal to it, and the
      // step in x is the chord's projection, L·cos α.
      for (size_t k = 1; k + 2 < out.size(); ++k) {
        const double mid = 0.5 * (out[k + 1].x() + out[k].x());
        const double ca = std::cos(std::asin(std::abs(mid) / rho));
        const double expect = chordStepLength(rho, tol / 2 * ca) * ca;
        EXPECT_NEAR(out[k + 1].x() - out[k].x(), expect, 2.5 * h + 0.01 * expect)
            << rho << " " << convex << " at " << mid;
      }
      double above, below;
      deviation(in, out, above, below);
      EXPECT_LE(above, 1e-12) << "a chord passes below a CL point";
      EXPECT_LE(below, tol + 1e-12);
    }
  }
}

TEST(ChordStep, MorePointsWhereCurvatureIsHigh) {
  // A pass over a gentle bump (ρ = 20) then a tight one (ρ = 1): more points on the tight one.
  std::vector<Vec3d> in;
  const double h = 0.005;
  for (double x = 0; x <= 8 + 1e-12; x += h) {
    double z = 0;
    if (x < 4)
      z = std::sqrt(400 - (x - 2) * (x - 2)) - 20;
    else
      z = std::sqrt(1 - std::min(1.0, (x - 6) * (x - 6) / 1.0)) * 1 - 1 + 0.0;
    in.emplace_back(x, 0, z);
  }
  const auto out = selectChordPoints(in, 0, 0.005);
  int gentle = 0, tight = 0;
  for (const auto& q : out) {
    if (q.x() > 0.5 && q.x() < 3.5) ++gentle;
    if (q.x() > 5.3 && q.x() < 6.7) ++tight;
  }
  EXPECT_GT(tight * 3.0 / 1.4, 3.0 * gentle) << gentle << " vs " << tight;
  double above, below;
  deviation(in, out, above, below);
  EXPECT_LE(above, 1e-12);
  EXPECT_LE(below, 0.005 + 1e-12);
  // A straight pass keeps its two ends.
  std::vector<Vec3d> line;
  for (int k = 0; k <= 100; ++k) line.emplace_back(0, k * 0.1, -0.01 * k);
  EXPECT_EQ(selectChordPoints(line, 1, 0.001).size(), 2u);
}
