// Accuracy of the measurement against analytic truths (issue 6), each at 0.1 and 0.05 mm voxels and
// with the program and part shifted by 0, 0.37 and 0.5 voxel against the grid (the blank, hence the
// grid, stays put), so no feature sits on the grid. Every case also checks the stated uncertainty
// (Measurement::uncertainty, 0.0207 voxel): |measured − analytic| <= uncertainty.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "simulator/measure.h"
#include "tests/simulator/measure_test_util.h"

namespace voxcam::simulator {
namespace {

using testutil::Cut;
using testutil::Program;

const double kVoxels[] = {0.1, 0.05};
const double kOffsets[] = {0.0, 0.37, 0.5};

// Ball R finishing a flat floor at z = o with passes along X every s (y = o + k·s).
Program floorPasses(double o, double s, double zTip, int k0, int k1) {
  Program p;
  p.rapid(-3, o + k0 * s, 2);
  for (int k = k0; k <= k1; ++k) {
    const double y = o + k * s;
    p.rapid(-3, y, 2);
    p.feed(-3, y, zTip);
    p.feed(9.5, y, zTip);
    p.rapid(9.5, y, 2);
  }
  return p;
}

Mesh floorPart(double o) {
  Aabb b;
  b.extend(Vec3d(o, o, -1 + o));
  b.extend(Vec3d(6 + o, 6 + o, o));
  return testutil::boxMesh(b);
}

const char* kFloorBlank = "box:-0.5,-0.5,-1.5,6.5,6.5,0.5";

// Analytic scallop of a ball R at stepover s on a flat floor: max and mean over a period.
double scallopMax(double R, double s) { return R - std::sqrt(R * R - s * s / 4); }
double scallopMean(double R, double s) {
  const double u = s / 2;  // mean of R − √(R² − x²) over [0, u]
  const double integral = 0.5 * (u * std::sqrt(R * R - u * u) + R * R * std::asin(u / R));
  return R - integral / u;
}

TEST(MeasureAccuracy, BallScallopOnFlatFloorAndConvergence) {
  const double R = 2, s = 0.6;
  const double hMax = scallopMax(R, s), hMean = scallopMean(R, s);
  double worst[2] = {0, 0};
  for (int vi = 0; vi < 2; ++vi) {
    const double voxel = kVoxels[vi];
    for (const double off : kOffsets) {
      const double o = off * voxel;
      const Program prog = floorPasses(o, s, o, -1, 11);
      MeasureOptions mo;
      mo.scallopLimit = 0.05;
      Cut cut(prog, "ball:4", kFloorBlank, voxel, floorPart(o), mo);
      const Measurement m = cut.measurer->run();
      const double errMax = m.scallop.max - hMax, errMean = m.scallop.mean - hMean;
      if (getenv("MEASURE_DEBUG"))
        for (const SurfaceSample& q : m.samples)
          if (!(q.flags & kSampleUncut) && q.deviation > 0.03)
            std::printf("  dbg p %.4f %.4f %.4f n %.2f %.2f %.2f dev %.5f flags %d move %u\n",
                        q.p.x(), q.p.y(), q.p.z(), q.n.x(), q.n.y(), q.n.z(), q.deviation, q.flags,
                        q.move);
      std::printf(
          "ball scallop voxel %.2f offset %.2f: max %.6f (analytic %.6f, err %+.2e) "
          "mean %.6f (analytic %.6f, err %+.2e) gouge %.2e samples %zu\n",
          voxel, off, m.scallop.max, hMax, errMax, m.scallop.mean, hMean, errMean, m.gougeMax,
          m.samples.size());
      const double issueTol = std::max(0.1 * hMax, 0.03 * voxel);
      EXPECT_NEAR(m.scallop.max, hMax, issueTol);
      EXPECT_NEAR(m.scallop.mean, hMean, std::max(0.1 * hMean, 0.03 * voxel));
      EXPECT_LE(std::abs(errMax), m.uncertainty);
      EXPECT_LE(m.gougeMax, 0.02 * voxel);
      EXPECT_NEAR(m.uncertainty, (4.0 / 256 + 0.005 + 1e-4) * voxel, 1e-12);
      worst[vi] = std::max(worst[vi], std::abs(errMax));
      // Every floor sample against the analytic profile (distance to the nearest pass).
      double perSample = 0;
      for (const SurfaceSample& smp : m.samples) {
        if (smp.n.z() < 0.99) continue;
        const double u = std::remainder(smp.p.y() - o, s);
        perSample = std::max(perSample, std::abs(smp.deviation - (R - std::sqrt(R * R - u * u))));
      }
      EXPECT_LE(perSample, m.uncertainty) << "voxel " << voxel << " offset " << off;
    }
  }
  // Converges: the error at 0.05 mm is no larger than at 0.1 mm (both far below the bound).
  std::printf("ball scallop worst |max error|: %.2e at 0.1, %.2e at 0.05\n", worst[0], worst[1]);
  EXPECT_LE(worst[1], worst[0] + 1e-5);
}

TEST(MeasureAccuracy, PlungeOf20MicronsFoundWithItsLine) {
  for (const double voxel : kVoxels)
    for (const double off : kOffsets) {
      const double o = off * voxel;
      Program prog = floorPasses(o, 0.3, o, -1, 21);
      prog.rapid(3.3 + o, 2.2 + o, 1);
      const int plungeLine = prog.feed(3.3 + o, 2.2 + o, o - 0.02);
      prog.feed(3.3 + o, 2.2 + o, 1);
      MeasureOptions mo;
      mo.scallopLimit = 0.05;
      Cut cut(prog, "ball:4", kFloorBlank, voxel, floorPart(o), mo);
      const Measurement m = cut.measurer->run();
      ASSERT_FALSE(m.gouges.empty()) << voxel << " " << off;
      const GougeRegion& g = m.gouges.front();
      std::printf(
          "plunge voxel %.2f offset %.2f: depth %.6f (err %+.2e) at (%.3f %.3f %.3f) "
          "lines %d.. exact %.6f confirmed %d regions %zu\n",
          voxel, off, g.depth, g.depth - 0.02, g.at.x(), g.at.y(), g.at.z(),
          g.lines.empty() ? -1 : g.lines[0], g.exactDepth, int(g.confirmed), m.gouges.size());
      EXPECT_NEAR(g.depth, 0.02, 0.002);
      EXPECT_LE(std::abs(g.depth - 0.02), m.uncertainty);
      EXPECT_EQ(m.gouges.size(), 1u);
      ASSERT_FALSE(g.lines.empty());
      EXPECT_EQ(g.lines.front(), plungeLine);
      EXPECT_NEAR(g.at.x(), 3.3 + o, voxel);
      EXPECT_NEAR(g.at.y(), 2.2 + o, voxel);
      EXPECT_TRUE(g.confirmed);
      EXPECT_NEAR(g.exactDepth, 0.02, m.uncertainty);
      // Dimple of a ball R = 2 sunk d = 0.02: radius √(2Rd − d²) ≈ 0.283 mm.
      const double rd = std::sqrt(2 * 2 * 0.02 - 0.0004);
      EXPECT_NEAR(g.area, kPi * rd * rd, 0.25 * kPi * rd * rd);
    }
}

TEST(MeasureAccuracy, RoughingAllowanceResidual) {
  for (const double voxel : kVoxels)
    for (const double off : kOffsets) {
      const double o = off * voxel;
      Program prog;
      prog.rapid(-3, o - 2, 2);
      for (int k = -1; k <= 4; ++k) {
        const double y = o + 2 * k;
        prog.rapid(-3, y, 2);
        prog.feed(-3, y, o + 0.3);
        prog.feed(9.5, y, o + 0.3);
        prog.rapid(9.5, y, 2);
      }
      MeasureOptions mo;
      mo.scallopLimit = 0.02;
      Cut cut(prog, "flat:4", kFloorBlank, voxel, floorPart(o), mo);
      const Measurement m = cut.measurer->run();
      double lo = 1e9, hi = -1e9;
      for (const SurfaceSample& smp : m.samples)
        if (smp.n.z() > 0.99) {
          lo = std::min(lo, smp.deviation);
          hi = std::max(hi, smp.deviation);
        }
      std::printf("allowance voxel %.2f offset %.2f: floor residual %.6f .. %.6f\n", voxel, off, lo,
                  hi);
      EXPECT_NEAR(lo, 0.3, 0.005);
      EXPECT_NEAR(hi, 0.3, 0.005);
      EXPECT_LE(std::max(std::abs(lo - 0.3), std::abs(hi - 0.3)), m.uncertainty);
      EXPECT_EQ(m.gougeMax, 0.0);
    }
}

// A ball R on the offset of a sphere: centre paths on the sphere of radius Rs + R + δ in chords
// whose sagitta stays below δ/2, so the tool never comes closer than Rs + δ/2 to the centre; the
// faceted part lies inside Rs. No gouge exists; a staircase reading would invent some.
TEST(MeasureAccuracy, NoFalseGougeOnSphere) {
  const double Rs = 2.0, R = 1.0, delta = 0.002;
  for (const double voxel : kVoxels)
    for (const double off : {0.0, 0.37}) {
      const double o = off * voxel;
      const Vec3d c(3 + o, 3 + o, o);
      const double rho = Rs + R + delta;
      Program prog;
      prog.rapid(c.x() - rho, c.y(), 4.5);
      for (double y = -rho + 0.125; y < rho; y += 0.25) {
        const double rl = std::sqrt(rho * rho - y * y);  // centre circle of this row
        const double dth = 2 * std::acos(1 - 0.5 * delta / rl);
        const int n = int(std::ceil(kPi / dth));
        prog.rapid(c.x() - rl, c.y() + y, 4.5);
        for (int i = 0; i <= n; ++i) {
          const double th = kPi * i / n;  // from −x over the top to +x
          prog.feed(c.x() - rl * std::cos(th), c.y() + y, c.z() + rl * std::sin(th) - R);
        }
        prog.rapid(c.x() + rl, c.y() + y, 4.5);
      }
      MeasureOptions mo;
      mo.refineGouges = 8;
      Cut cut(prog, "ball:2", "box:0,0,-3,6,6,3", voxel, testutil::sphereMesh(c, Rs, 24, 48), mo);
      const Measurement m = cut.measurer->run();
      double minTop = 1e9;
      for (const SurfaceSample& smp : m.samples)
        if (smp.n.z() > 0.3) minTop = std::min(minTop, smp.deviation);
      std::printf(
          "sphere voxel %.2f offset %.2f: max gouge %.2e, min deviation on the top %.2e, "
          "regions %zu samples %zu\n",
          voxel, off, m.gougeMax, minTop, m.gouges.size(), m.samples.size());
      EXPECT_LE(m.gougeMax, 0.02 * voxel);
      EXPECT_GE(minTop, -0.02 * voxel);
    }
}

// 4-axis: a ball R rolls around a cylinder of radius Rc (A 0 → 360° at tip radius Rc), passes
// every s along X. The swept tube leaves R − √(R² − s²/4) between passes, like a floor; the
// faceted part (vertices on Rc) adds up to its sagitta Rc(1 − cos(π/N)) at facet centres.
TEST(MeasureAccuracy, FourAxisCylinderScallop) {
  const double Rc = 3, R = 1, s = 0.5, L = 3;
  const int N = 180;
  const double sag = Rc * (1 - std::cos(kPi / N));
  const double hMax = scallopMax(R, s);
  for (const double voxel : kVoxels)
    for (const double off : {0.0, 0.37}) {
      const double o = off * voxel;
      Program prog;
      prog.rapid(o - 2 * s, 0, 5, 0);
      for (int k = -2; k * s <= L + 2 * s; ++k) {
        const double x = o + k * s;
        prog.rapid(x, 0, 5, 0);
        prog.feed(x, 0, Rc, 0);
        for (int a = 30; a <= 360; a += 30) prog.feed(x, 0, Rc, a);
        prog.rapid(x, 0, 5, 360);
        prog.rapid(x, 0, 5, 0);
      }
      MeasureOptions mo;
      mo.scallopLimit = 0.1;
      const auto t0 = std::chrono::steady_clock::now();
      Cut cut(prog, "ball:2", "cyl:-1.5,4.5,3.3", voxel, testutil::cylinderXMesh(o, o + L, Rc, N),
              mo);
      const auto t1 = std::chrono::steady_clock::now();
      const Measurement m = cut.measurer->run();
      const auto t2 = std::chrono::steady_clock::now();
      std::printf(
          "  4-axis: simulate+setup %.2f s, measure %.2f s, %zu samples, %zu refine evals\n",
          std::chrono::duration<double>(t1 - t0).count(),
          std::chrono::duration<double>(t2 - t1).count(), m.samples.size(), m.refinedEvaluations);
      // The scallop on the side, away from the caps by a stepover.
      double maxSide = 0;
      for (const SurfaceSample& smp : m.samples)
        if (std::abs(smp.n.x()) < 0.01 && smp.p.x() > o + s && smp.p.x() < o + L - s)
          maxSide = std::max(maxSide, smp.deviation);
      std::printf(
          "4-axis voxel %.2f offset %.2f: scallop max %.6f (analytic %.6f .. %.6f), side "
          "sample max %.6f, gouge %.2e\n",
          voxel, off, m.scallop.max, hMax, hMax + sag, maxSide, m.gougeMax);
      EXPECT_GE(m.scallop.max, hMax - m.uncertainty);
      EXPECT_LE(m.scallop.max, hMax + sag + m.uncertainty);
      EXPECT_NEAR(m.scallop.max, hMax, std::max(0.1 * hMax, 0.03 * voxel));
      EXPECT_LE(m.gougeMax, 0.02 * voxel);
    }
}

}  // namespace
}  // namespace voxcam::simulator
