// The part BVH of the CUDA backend's residual pre-filter (measure_bvh.h), on the host: its
// point-triangle distance equals the CGAL MeshQuery's, its range query answers "a triangle within
// r" exactly as the brute force over all triangles does, and on a case whose residuals the host
// does correct (stock left along an L-shaped part's inner wall), every sample that the
// correction changes is one the filter passes on to the host.
#include "simulator/measure_bvh.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "core/mesh_query.h"
#include "simulator/measure.h"
#include "tests/simulator/measure_test_util.h"

namespace voxcam::simulator {
namespace {

using testutil::Cut;
using testutil::Program;

std::vector<double> vertsOf(const Mesh& m) {
  std::vector<double> v(9 * m.triangles.size());
  for (size_t t = 0; t < m.triangles.size(); ++t)
    for (int c = 0; c < 3; ++c)
      for (int a = 0; a < 3; ++a) v[9 * t + 3 * size_t(c) + size_t(a)] = m.corner(t, c)[a];
  return v;
}

TEST(MeasureBvh, DistanceAndRangeQueryMatchCgalAndBruteForce) {
  Mesh m = testutil::sphereMesh(Vec3d(1, 2, 3), 5, 24, 48);
  const Mesh cyl = testutil::cylinderXMesh(-8, 8, 1.5, 40);
  const int off = int(m.vertices.size());
  for (const Vec3d& p : cyl.vertices) m.vertices.push_back(p);
  for (const auto& t : cyl.triangles) m.triangles.emplace_back(t[0] + off, t[1] + off, t[2] + off);
  const MeshQuery q(m);
  const std::vector<double> verts = vertsOf(m);
  const detail::PartBvh bvh = detail::buildPartBvh(verts);
  ASSERT_FALSE(bvh.nodes.empty());
  ASSERT_EQ(bvh.tri.size(), verts.size());
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ux(-10, 10), uy(-5, 9), uz(-4, 10);
  double worst = 0;
  for (int k = 0; k < 3000; ++k) {
    const Vec3d p(ux(rng), uy(rng), uz(rng));
    const double pq[3] = {p.x(), p.y(), p.z()};
    double brute2 = 1e300;
    for (size_t t = 0; t < m.triangles.size(); ++t) {
      const double* tr = verts.data() + 9 * t;
      brute2 = std::min(brute2, detail::pointTriangleDist2(pq, tr, tr + 3, tr + 6));
    }
    const double d = std::sqrt(brute2), dc = q.unsignedDistance(p);
    worst = std::max(worst, std::abs(d - dc));
    // Just above the distance: found; just below: not.
    EXPECT_TRUE(detail::anyTriangleWithin(bvh.nodes.data(), bvh.tri.data(), pq, d + 1e-10));
    EXPECT_FALSE(detail::anyTriangleWithin(bvh.nodes.data(), bvh.tri.data(), pq, d - 1e-10));
  }
  std::printf("BVH vs CGAL: worst |distance diff| %.2e mm over 3000 points, %zu nodes\n", worst,
              bvh.nodes.size());
  EXPECT_LE(worst, 1e-12);
}

TEST(MeasureBvh, DegenerateTriangleCountsAsNear) {
  // A zero-area triangle (collinear corners) next to the point, one real triangle far away.
  const std::vector<double> verts = {0, 0, 0, 1, 0, 0, 2, 0, 0,  // degenerate
                                     0, 0, 10, 1, 0, 10, 0, 1, 10};
  const detail::PartBvh bvh = detail::buildPartBvh(verts);
  const double p[3] = {0.5, 0.1, 0};
  EXPECT_TRUE(detail::anyTriangleWithin(bvh.nodes.data(), bvh.tri.data(), p, 0.2));
  EXPECT_FALSE(detail::anyTriangleWithin(bvh.nodes.data(), bvh.tri.data(), p, -1));
}

// L-shaped part (floor z = 0 for y < 4, a wall y = 4 rising to z = 2): measure_test.cpp's lPart.
Mesh lPart() {
  const double P[6][2] = {{0, -1}, {6, -1}, {6, 2}, {4, 2}, {4, 0}, {0, 0}};  // CCW in (y, z)
  Mesh m;
  for (int e = 0; e < 2; ++e)
    for (const auto& q : P) m.vertices.emplace_back(e ? 6.0 : 0.0, q[0], q[1]);
  for (int i = 0; i < 6; ++i) {
    const int a0 = i, b0 = (i + 1) % 6, a1 = 6 + i, b1 = 6 + (i + 1) % 6;
    m.triangles.emplace_back(a0, b0, b1);
    m.triangles.emplace_back(a0, b1, a1);
  }
  const int fan[4][2] = {{5, 0}, {0, 1}, {1, 2}, {2, 3}};
  for (const auto& f : fan) {
    m.triangles.emplace_back(6 + 4, 6 + f[0], 6 + f[1]);
    m.triangles.emplace_back(4, f[1], f[0]);
  }
  return m;
}

// The filter's rule on the host (measure.cpp: residualCheckFrom, residualTol, margin 1e-7 mm):
// every sample whose residual correction changes its reading must be flagged.
TEST(MeasureBvh, ResidualFilterPassesEveryCorrectedSampleOn) {
  Program p;
  p.rapid(-2, -1, 3);
  for (int k = 0; k <= 8; ++k) {
    const double y = std::min(-1 + 0.5 * k, 2.6);
    p.rapid(-2, y, 3);
    p.feed(-2, y, 0.3);
    p.feed(8, y, 0.3);
    p.rapid(8, y, 3);
  }
  const double voxel = 0.1;
  const Mesh part = lPart();
  Cut cut(p, "flat:2", "box:0,0,-1,6,6,2", voxel, part);
  const detail::PartBvh bvh = detail::buildPartBvh(vertsOf(part));
  const SampleVector S = cut.measurer->sampleSurface();
  const double from = 0.1 * voxel + 1e-6, tol = 1e-6 + 0.1 * voxel, margin = 1e-7;
  size_t changed = 0, flagged = 0, checked = 0;
  for (size_t i = 0; i < S.size(); i += 3) {
    const SurfaceSample& s = S[i];
    const PointDeviation a = cut.measurer->alongNormal(s.p, s.n);
    if (!(a.deviation > from)) continue;
    ++checked;
    const Vec3d qv = s.p + a.deviation * s.n;
    const double q[3] = {qv.x(), qv.y(), qv.z()};
    const bool flag =
        detail::anyTriangleWithin(bvh.nodes.data(), bvh.tri.data(), q, a.deviation - tol + margin);
    flagged += flag;
    const PointDeviation d = cut.measurer->deviation(s.p, s.n);
    if (d.deviation != a.deviation) {
      ++changed;
      EXPECT_TRUE(flag) << "corrected but not flagged at " << s.p.transpose();
    }
  }
  std::printf("residual filter: %zu residual samples checked, %zu corrected, %zu flagged\n",
              checked, changed, flagged);
  EXPECT_GT(changed, 10u);  // the case does exercise the correction
  EXPECT_LT(flagged, checked);  // and the filter does spare the host most of the CGAL queries
}

}  // namespace
}  // namespace voxcam::simulator
