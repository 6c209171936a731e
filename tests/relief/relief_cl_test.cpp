// CL points by the inverse offset: gouge-free against the analytic relief (and touching it) on the
// flat for ball, flat and vee cutters; on the cylinder in exact mode; the paper's wrap measurably
// gouging on a steep relief with a small radius.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "core/cutter.h"
#include "planner/relief/cylinder_cl.h"
#include "planner/relief/flat_cl.h"
#include "planner/relief/span_edge.h"

using namespace voxcam;
using namespace voxcam::relief;

namespace {

FieldGrid field(double W, double H, double s, bool periodic,
                const std::function<double(double, double)>& f) {
  FieldGrid g;
  g.sx = g.sv = s;
  g.nx = int(std::round(W / s)) + 1;
  g.periodicV = periodic;
  g.nv = periodic ? int(std::round(H / s)) : int(std::round(H / s)) + 1;
  g.z.resize(size_t(g.nx * g.nv));
  for (int j = 0; j < g.nv; ++j)
    for (int i = 0; i < g.nx; ++i) g.at(i, j) = float(f(g.x(i), g.v(j)));
  return g;
}

// Smooth but steep: a Gaussian dimple 2 mm deep and a ridge with flanks up to ~60°, within [−2, 0].
// (Sharp creases would make the error between grid samples first order, which is not the
// inverse offset's error but the sampling's: the part is the sampled surface.)
double flatRelief(double x, double y) {
  const double d2 = (x - 5) * (x - 5) + (y - 5) * (y - 5);
  double z = -2 * std::exp(-d2 / 4);
  const double ridge = -2 + 1.7 * std::exp(-(x - 11) * (x - 11) / 0.8);
  if (x > 8) z = std::min(z, ridge);
  return std::min(0.0, z);
}

// Worst penetration (> 0: gouge) of the analytic surface into the cutter over CL points, with
// the surface sampled finely under each footprint; also the closest approach (should be ~0).
void flatCheck(const std::vector<std::vector<Vec3d>>& passes, const Cutter& c,
               const std::function<double(double, double)>& f, double& gouge, double& gap) {
  gouge = -kInf;
  gap = kInf;
  const double rt = c.radius(), h = 0.025;
  for (size_t pi = 0; pi < passes.size(); pi += 2)
    for (size_t k = 0; k < passes[pi].size(); k += 9) {
      const auto& p = passes[pi];
      const Vec3d q = p[k];
      double worst = -kInf;
      for (double dy = -rt; dy <= rt; dy += h)
        for (double dx = -rt; dx <= rt; dx += h) {
          const double r = std::hypot(dx, dy);
          if (r > rt) continue;
          const double x = q.x() + dx, y = q.y() + dy;
          if (x < 0 || x > 16 || y < 0 || y > 10) continue;
          worst = std::max(worst, f(x, y) - (q.z() + c.heightAt(r)));
        }
      gouge = std::max(gouge, worst);
      gap = std::min(gap, -worst);
    }
}

}  // namespace

TEST(ReliefCl, FlatInverseOffsetIsGougeFreeAndTouches) {
  const FieldGrid f = field(16, 10, 0.02, false, flatRelief);
  for (const char* spec : {"ball:3", "flat:2", "vee:3:90"}) {
    const Cutter c = Cutter::parse(spec);
    PassOptions o;
    o.stepover = 0.77;
    auto passes = flatClPasses(f, c, o);
    ASSERT_EQ(passes.size(), 14u);
    ASSERT_EQ(passes[0].size(), size_t(f.nx));
    double gouge, gap;
    flatCheck(passes, c, flatRelief, gouge, gap);
    // Between grid samples the surface may rise by ~s²/(4ρ) (ball) or s·slope (sharp features).
    const double tol = c.kind() == CutterKind::Ball ? 2e-3 : 0.02;
    EXPECT_LE(gouge, tol) << spec;
    EXPECT_LE(gap, 1e-3) << spec << ": somewhere the tool touches";
    o.dir = PassDir::V;
    passes = flatClPasses(f, c, o);
    flatCheck(passes, c, flatRelief, gouge, gap);
    EXPECT_LE(gouge, tol) << spec << " V";
  }
}

TEST(ReliefCl, FlatBallOnAPlaneSitsOnIt) {
  const FieldGrid f = field(6, 6, 0.05, false, [](double, double) { return -1.25; });
  PassOptions o;
  o.stepover = 1;
  const auto passes = flatClPasses(f, Cutter::ball(2), o);
  EXPECT_NEAR(passes[3][40].z(), -1.25, 1e-5);
}

namespace {

// A steep relief on a small cylinder: a 2.5 mm deep groove around with steep smooth walls (a
// super-Gaussian), and a Gaussian dimple; v is the arc length at R.
double cylRelief(double x, double s) {
  const double g = (s - 6) / 1.2;
  double z = -2.5 * std::exp(-g * g * g * g);
  const double d2 = (x - 4) * (x - 4) + (s - 14) * (s - 14);
  z = std::min(z, -1.5 * std::exp(-d2 / 2));
  return z;
}

// Penetration of the analytic cylinder relief into the tool at each CL (x, s, Z), in 3D with the
// tool along the radial direction: max over surface points of −signedDistance.
double cylinderGouge(const std::vector<std::vector<Vec3d>>& passes, double R, const Cutter& c,
                     double H) {
  double worst = -kInf;
  const double rt = c.radius();
  for (const auto& p : passes)
    for (size_t k = 0; k < p.size(); k += 4) {
      const Vec3d q = p[k];
      const double A = q.y() / R;
      const Vec3d tip(q.x(), -q.z() * std::sin(A), q.z() * std::cos(A));
      const Vec3d axis(0, -std::sin(A), std::cos(A));
      for (double ds = -1.6 * rt; ds <= 1.6 * rt; ds += 0.02)
        for (double dx = -rt; dx <= rt; dx += 0.02) {
          const double x = q.x() + dx, s = q.y() + ds;
          if (x < 0 || x > 8) continue;
          const double rho = R + (s >= 0 && s <= H ? cylRelief(x, s) : 0.0);
          const double phi = s / R;
          const Vec3d P(x, -rho * std::sin(phi), rho * std::cos(phi));
          worst = std::max(worst, -c.signedDistance(P, tip, axis));
        }
    }
  return worst;
}

}  // namespace

TEST(ReliefCl, CylinderExactIsGougeFreeAndPaperGouges) {
  const double R = 6, H = 20;
  const FieldGrid f = field(8, H, 0.025, false, cylRelief);
  const Cutter c = Cutter::ball(2);
  PassOptions o;
  o.stepover = 1.0;
  o.dir = PassDir::V;
  std::vector<std::vector<Vec3d>> exact = cylinderClPasses(f, R, c, o, WrapMode::Exact);
  std::vector<std::vector<Vec3d>> paper = cylinderClPasses(f, R, c, o, WrapMode::Paper);
  // Keep the passes crossing the groove and the dimple.
  auto pick = [](std::vector<std::vector<Vec3d>>& v) {
    std::vector<std::vector<Vec3d>> out;
    for (size_t k = 0; k < v.size(); k += 2) out.push_back(v[k]);
    v = out;
  };
  pick(exact);
  pick(paper);
  const double ge = cylinderGouge(exact, R, c, H), gp = cylinderGouge(paper, R, c, H);
  std::printf("cylinder relief: deepest penetration into the tool, exact %.1f um, paper %.1f um\n", 1e3 * ge,
              1e3 * gp);
  EXPECT_LE(ge, 3e-3) << "exact wrap gouges " << ge;
  EXPECT_GT(gp, 0.03) << "the paper's wrap should gouge this steep relief: " << gp;
  // Where the relief is flat, both agree: the tip on the surface radius.
  PassOptions u;
  u.stepover = 100;
  const auto flatRow = cylinderClPasses(f, R, c, u, WrapMode::Exact);
  EXPECT_NEAR(flatRow[0][20].z(), R, 1e-6);  // s = 0: white, x = 0.4
}

TEST(ReliefCl, CylinderFullWrapPassesAreContinuousAcrossTheSeam) {
  const double R = 5;
  const double H = 2 * kPi * R;
  const FieldGrid f =
      field(4, H, H / 400, true, [](double, double s) { return -0.5 - 0.5 * std::cos(s / 5); });
  PassOptions o;
  o.stepover = 2;
  o.dir = PassDir::V;
  const auto passes = cylinderClPasses(f, R, Cutter::ball(1), o, WrapMode::Exact);
  ASSERT_FALSE(passes.empty());
  const auto& p = passes[1];
  ASSERT_EQ(p.size(), size_t(f.nv + 1));
  EXPECT_NEAR(p.back().y(), H, 1e-9);
  EXPECT_NEAR(p.back().z(), p.front().z(), 1e-9);  // the same pose one turn later
}

#include "planner/gouge_free.h"
#include "planner/relief/grid_drop.h"

TEST(ReliefCl, BlockPrunedDropEqualsThePlannersBruteForce) {
  // Random rough relief: pruning must not change a single value.
  FieldGrid f = field(12, 9, 0.05, false, [](double x, double y) {
    return -1.5 + 0.6 * std::sin(3.1 * x) * std::cos(2.3 * y) + 0.4 * std::sin(7.7 * x + 5.3 * y);
  });
  uint32_t seed = 12345;
  for (float& z : f.z) {
    seed = seed * 1664525u + 1013904223u;
    z += float((seed >> 8) % 1000) * 2e-4f;
  }
  const HeightMap hm = toHeightMap(f);
  // (flat:1.52, not 1.5: cells exactly on the rim are in or out by rounding in the two stencils.)
  for (const char* spec : {"ball:3", "flat:1.52", "vee:2:60", "bull:3:0.5"}) {
    const Cutter c = Cutter::parse(spec);
    const planner::DropKernel k = planner::makeDropKernel(c, f.sx, 1);
    const planner::DropMap map(hm, k);
    const GridDrop drop(f, c);
    std::vector<Vec3d> pts;
    for (int j = -3; j < f.nv + 3; j += 7)
      for (int i = -3; i < f.nx + 3; i += 3) pts.emplace_back(f.x(i), f.v(j), 0);
    std::vector<Vec3d> ref = pts;
    planner::DropRequest req;
    req.part = &map;
    planner::dropPoints(req, ref);
    size_t n = 0;
    for (int j = -3; j < f.nv + 3; j += 7)
      for (int i = -3; i < f.nx + 3; i += 3, ++n) {
        if (ref[n].z() < -1e20) continue;  // no material under the cutter
        EXPECT_NEAR(drop.tipZ(i, j), ref[n].z(), 2e-5) << spec << " at " << i << "," << j;
      }
  }
}

TEST(ReliefCl, StraightMovesBetweenSamplesClearAStepWall) {
  // A one-sample step 2 mm high: consecutive CL points jump; the straight move between them must
  // still keep every grid sample out of the tool (the raised lower end, flat_cl.cpp).
  const FieldGrid f =
      field(6, 3, 0.05, false, [](double x, double y) { return x < 3.01 + 0.3 * y ? 0.0 : -2.0; });
  for (const char* spec : {"ball:1.5", "flat:1", "vee:2:90"}) {
    const Cutter c = Cutter::parse(spec);
    PassOptions o;
    o.stepover = 0.5;
    const auto passes = flatClPasses(f, c, o);
    double worst = -kInf;
    for (const auto& p : passes)
      for (size_t k = 0; k + 1 < p.size(); ++k)
        for (int t = 1; t < 10; ++t) {
          const Vec3d q = p[k] + (p[k + 1] - p[k]) * (t / 10.0);
          const int i0 = std::max(0, int((q.x() - c.radius()) / f.sx) - 1),
                    i1 = std::min(f.nx - 1, int((q.x() + c.radius()) / f.sx) + 1);
          const int j0 = std::max(0, int((q.y() - c.radius()) / f.sv) - 1),
                    j1 = std::min(f.nv - 1, int((q.y() + c.radius()) / f.sv) + 1);
          for (int j = j0; j <= j1; ++j)
            for (int i = i0; i <= i1; ++i) {
              const double r = std::hypot(f.x(i) - q.x(), f.v(j) - q.y());
              if (r > c.radius()) continue;
              worst = std::max(worst, f.at(i, j) - (q.z() + c.heightAt(r)));
            }
        }
    // Pairs with small jumps are not guarded: their error between samples is second order (< 1 µm here).
    EXPECT_LE(worst, 1e-3) << spec;
  }
}

TEST(ReliefCl, BlockPrunedDropOnRectangularCells) {
  // sx ≠ sv (a height that is no whole number of square cells): the same values as visiting
  // every cell with the exact distances.
  FieldGrid f = field(6, 4, 0.05, false, [](double x, double y) {
    return -1.5 + 0.6 * std::sin(3.1 * x) * std::cos(2.3 * y);
  });
  f.sv = 0.0537;
  for (int j = 0; j < f.nv; ++j)
    for (int i = 0; i < f.nx; ++i)
      f.at(i, j) = float(-1.5 + 0.6 * std::sin(3.1 * f.x(i)) * std::cos(2.3 * f.v(j)) +
                         0.2 * std::sin(7.7 * f.x(i) + 5.3 * f.v(j)));
  for (const char* spec : {"ball:1.5", "flat:0.8", "vee:1:60", "bull:1.5:0.3"}) {
    const Cutter c = Cutter::parse(spec);
    const GridDrop drop(f, c);
    for (int j = -2; j < f.nv + 2; j += 5)
      for (int i = -2; i < f.nx + 2; i += 7) {
        float brute = -1e30f;
        for (int jj = 0; jj < f.nv; ++jj)
          for (int ii = 0; ii < f.nx; ++ii) {
            const double r = std::hypot((ii - i) * f.sx, (jj - j) * f.sv);
            if (r > c.radius() * (1 + 1e-12)) continue;
            const double hv = c.heightAt(std::min(r, c.radius()));
            float hf = float(hv);
            if (double(hf) > hv) hf = std::nextafter(hf, -std::numeric_limits<float>::infinity());
            brute = std::max(brute, f.at(ii, jj) - hf);
          }
        if (brute < -1e20f) continue;
        EXPECT_EQ(drop.tipZ(i, j), brute) << spec << " at " << i << "," << j;
      }
  }
}

TEST(ReliefCl, FlatEdgesKeepTheStockBeyondTheSpan) {
  // Black up to every edge: beyond [0, W] × [0, H] the top Z = 0 stays, so a ball whose axis is d
  // inside an edge stops at −h(d), and every move between samples stays above that too.
  const double W = 8, H = 5, D = 1.5;
  const FieldGrid f = field(W, H, 0.25, false, [&](double, double) { return -D; });
  const Cutter c = Cutter::ball(2);
  auto h = [&](double d) { return 1 - std::sqrt(std::max(0.0, 1 - d * d)); };
  for (const PassDir dir : {PassDir::U, PassDir::V}) {
    PassOptions o;
    o.stepover = 0.5;
    o.dir = dir;
    const auto passes = flatClPasses(f, c, o);
    for (const auto& p : passes) {
      for (size_t k = 0; k < p.size(); ++k) {
        const Vec3d q = p[k];
        const double d = std::min({q.x(), W - q.x(), q.y(), H - q.y()});
        const double floor = d < 1 ? -h(d) : -D;
        EXPECT_GE(q.z(), floor - 1e-9) << q.transpose();
        if (k + 1 == p.size()) continue;
        for (int t = 1; t < 50; ++t) {
          const Vec3d m = q + (p[k + 1] - q) * (t / 50.0);
          const double dm = std::min({m.x(), W - m.x(), m.y(), H - m.y()});
          if (dm < 1) {
            EXPECT_GE(m.z(), -h(dm) - 1e-9) << m.transpose();
          }
        }
      }
    }
    // On an edge the tool only touches the stock's edge (lifted by the first move's dip, both
    // its ends raised: ~s²·h″/8); a radius in, the floor.
    const auto& mid = passes[passes.size() / 2];
    EXPECT_GE(mid.front().z(), 0);
    EXPECT_LE(mid.front().z(), 0.25 * 0.25 / 8 * 1.1);
    for (const Vec3d& q : mid) {
      const double d = dir == PassDir::U ? std::min(q.x(), W - q.x()) : std::min(q.y(), H - q.y());
      if (d >= 1 + 1e-9) {
        EXPECT_NEAR(q.z(), -D, 1e-5) << q.transpose();
      }
    }
  }
  // The edge passes themselves run along the stock's edge at its top.
  PassOptions o;
  o.stepover = 0.5;
  const auto passes = flatClPasses(f, c, o);
  for (const Vec3d& q : passes.front()) EXPECT_NEAR(q.z(), 0, 1e-9);
}

TEST(ReliefCl, CylinderEdgesKeepTheStockBeyondTheArc) {
  // A partial wrap cut to R − D everywhere: at A = 0 and A = H/R the tip stays at R; in between
  // it follows e(δ) (span_edge.h) down to the floor, for the sampled drops (paper wrap, exact
  // wrap with a non-ball cutter) and the mesh drop alike.
  const double R = 8, H = 10, D = 1.2;
  const FieldGrid f = field(4, H, 0.05, false, [&](double, double) { return -D; });
  for (const char* spec : {"ball:2", "flat:2"}) {
    const Cutter c = Cutter::parse(spec);
    const CylinderEdge edge(c, R);
    for (const WrapMode mode : {WrapMode::Exact, WrapMode::Paper}) {
      PassOptions o;
      o.stepover = 1;
      o.dir = PassDir::V;
      const auto passes = cylinderClPasses(f, R, c, o, mode);
      const auto& p = passes[2];
      // (Lifted by the first move's dip, ~s²/8 times the floor's bend.)
      EXPECT_GE(p.front().z(), R) << spec;
      EXPECT_LE(p.front().z(), R + 1e-3) << spec;
      EXPECT_GE(p.back().z(), R) << spec;
      EXPECT_LE(p.back().z(), R + 1e-3) << spec;
      for (size_t k = 0; k + 1 < p.size(); ++k) {
        const double s = p[k].y();
        EXPECT_GE(p[k].z(), std::max(edge.floor(s / R), edge.floor((H - s) / R)) - 1e-9);
        EXPECT_LE(edge.violation(s / R, p[k].z(), p[k + 1].y() / R, p[k + 1].z()), 1e-9);
        EXPECT_LE(edge.violation((H - s) / R, p[k].z(), (H - p[k + 1].y()) / R, p[k + 1].z()),
                  1e-9);
      }
      // Mid-arc, out of the edges' reach, the floor R − D (the exact ball also rests on it).
      EXPECT_NEAR(p[p.size() / 2].z(), R - D, 2e-3) << spec;
    }
  }
}
