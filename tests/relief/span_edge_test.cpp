// The stock beyond the image's span as a floor under the tool (span_edge.h), against brute force:
// the flat floor −h(d), the cylinder's e(δ) = max over the edge plane's points of ρ cos δ −
// h(ρ sin δ), and the worst dip of a straight move under either, for several cutters.
#include "planner/relief/span_edge.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/math.h"

using namespace voxcam;
using namespace voxcam::relief;

namespace {

const char* kCutters[] = {"ball:2", "flat:2", "vee:3:90", "bull:3:0.5", "taper:2:0.5:20"};

// Largest f on [0, 1] by dense sampling, then twice again densely around the best sample
// (kinks of a profile put the maximum between samples).
template <class F>
double denseMax(const F& f, int n) {
  double lo = 0, hi = 1, best = -kInf;
  for (int level = 0; level < 3; ++level) {
    double arg = lo;
    for (int k = 0; k <= n; ++k) {
      const double t = lo + (hi - lo) * k / n, v = f(t);
      if (v > best) {
        best = v;
        arg = t;
      }
    }
    const double w = (hi - lo) / n;
    lo = std::max(0.0, arg - w);
    hi = std::min(1.0, arg + w);
  }
  return best;
}

// e(δ) by dense sampling of the plane's points (ρ from 0 to R).
double bruteCylinderFloor(const Cutter& c, double R, double d) {
  if (d <= 0) return R;
  return denseMax(
      [&](double t) {
        const double rho = R * t, l = rho * std::sin(d);
        return l > c.radius() ? -kInf : rho * std::cos(d) - c.heightAt(l);
      },
      4000);
}

}  // namespace

TEST(SpanEdge, FlatFloorIsTheProfileAtTheEdgeDistance) {
  const Cutter c = Cutter::parse("ball:2");
  EXPECT_EQ(flatEdgeFloor(c, 0.0), 0.0);
  EXPECT_EQ(flatEdgeFloor(c, -0.3), 0.0);  // over the stock beyond
  EXPECT_NEAR(flatEdgeFloor(c, 0.6), -(1 - std::sqrt(1 - 0.36)), 1e-12);
  EXPECT_EQ(flatEdgeFloor(c, 1.2), -kInf);  // out of reach
}

TEST(SpanEdge, CylinderFloorMatchesBruteForce) {
  for (const char* spec : kCutters) {
    const Cutter c = Cutter::parse(spec);
    for (const double R : {3.0, 15.0}) {
      const CylinderEdge e(c, R);
      EXPECT_EQ(e.floor(0), R) << spec;
      EXPECT_EQ(e.floor(-0.1), R) << spec;
      double prev = kInf;
      for (int k = 1; k <= 40; ++k) {
        const double d = 0.3 * k / 40 * c.radius() / R * 3;
        const double got = e.floor(d), want = bruteCylinderFloor(c, R, d);
        EXPECT_NEAR(got, want, 1e-8) << spec << " R " << R << " δ " << d;
        EXPECT_LE(got, prev + 1e-12) << spec << ": the floor falls away from the edge";
        prev = got;
      }
    }
  }
}

TEST(SpanEdge, MoveViolationsMatchBruteForce) {
  // The worst dip of a straight move between two poses near the edge, on or a little above their
  // floors, against the floor sampled densely along the move (only a dip, > 0, has to be exact).
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  for (const char* spec : kCutters) {
    const Cutter c = Cutter::parse(spec);
    const double rc = c.radius(), R = 6;
    const CylinderEdge e(c, R);
    int dips = 0;
    for (int k = 0; k < 200; ++k) {
      const double da = 1.2 * rc * u(rng), db = std::max(0.0, da + (u(rng) - 0.5) * 0.4);
      const double lift = 0.002 * u(rng);
      double za = flatEdgeFloor(c, da) + lift, zb = flatEdgeFloor(c, db) + lift;
      if (std::isfinite(za) && std::isfinite(zb)) {
        const double brute = denseMax(
            [&](double t) { return flatEdgeFloor(c, da + (db - da) * t) - (za + (zb - za) * t); },
            2000);
        const double got = std::max(0.0, flatEdgeViolation(c, da, za, db, zb));
        EXPECT_GE(got, std::max(0.0, brute) - 1e-9) << spec << " flat " << da << " " << db;
        EXPECT_LE(got, std::max(0.0, brute) + 1e-7) << spec << " flat " << da << " " << db;
        dips += got > 0;
      }
      const double a = da / R, b = db / R;
      za = e.floor(a) + lift;
      zb = e.floor(b) + lift;
      const double brute =
          denseMax([&](double t) { return e.floor(a + (b - a) * t) - (za + (zb - za) * t); }, 400);
      const double got = std::max(0.0, e.violation(a, za, b, zb));
      EXPECT_GE(got, std::max(0.0, brute) - 1e-9) << spec << " cylinder " << a << " " << b;
      EXPECT_LE(got, std::max(0.0, brute) + 1e-7) << spec << " cylinder " << a << " " << b;
      dips += got > 0;
    }
    if (c.kind() == CutterKind::Ball) {
      EXPECT_GT(dips, 0) << "some moves dip between their ends";
    }
  }
}
