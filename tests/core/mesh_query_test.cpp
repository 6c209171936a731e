#include "core/mesh_query.h"

#include <gtest/gtest.h>

#include <random>
#include <thread>

#include "core/errors.h"
#include "core/mesh_test_util.h"

namespace voxcam {
namespace {

using testing::icosphere;
using testing::unitCube;

constexpr double kR = 10.0;

// The icosphere is convex, so its exact truth comes from its face planes n·x = h: inside iff
// every plane value is negative, and inside the distance to the surface is the nearest plane.
struct Planes {
  std::vector<Vec3d> n;
  std::vector<double> h;
  explicit Planes(const Mesh& m) {
    for (size_t t = 0; t < m.size(); ++t) {
      const Vec3d a = m.corner(t, 0);
      const Vec3d nn = (m.corner(t, 1) - a).cross(m.corner(t, 2) - a).normalized();
      n.push_back(nn);
      h.push_back(nn.dot(a));
    }
  }
  double maxPlane(const Vec3d& p) const {
    double v = -kInf;
    for (size_t i = 0; i < n.size(); ++i) v = std::max(v, n[i].dot(p) - h[i]);
    return v;
  }
  double inradius() const { return *std::min_element(h.begin(), h.end()); }
};

class MeshQueryIco : public ::testing::Test {
 protected:
  Mesh mesh = icosphere(kR, 3);
  Planes planes{mesh};
  MeshQuery query{mesh};
};

TEST_F(MeshQueryIco, SignedDistanceMatchesThePolyhedron) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.5 * kR, 1.5 * kR);
  const double rin = planes.inradius();
  ASSERT_GT(rin, 0.98 * kR);
  int inside = 0, outside = 0;
  for (int i = 0; i < 2000; ++i) {
    const Vec3d p(u(rng), u(rng), u(rng));
    const double m = planes.maxPlane(p);
    const double d = query.signedDistance(p);
    if (m < 0) {
      ++inside;
      EXPECT_NEAR(d, m, 1e-9) << p.transpose();
    } else {
      ++outside;
      // Outside a convex body the distance is at least the largest plane value, and the body
      // lies between the insphere and the circumsphere.
      EXPECT_GE(d, m - 1e-9);
      EXPECT_GE(d, p.norm() - kR - 1e-9);
      EXPECT_LE(d, p.norm() - rin + 1e-9);
    }
    const Vec3d c = query.closestPoint(p);
    EXPECT_NEAR((c - p).norm(), std::abs(d), 1e-9);
    EXPECT_NEAR(planes.maxPlane(c), 0.0, 1e-9);  // on the surface
    EXPECT_NEAR(query.unsignedDistance(p), std::abs(d), 1e-12);
  }
  EXPECT_GT(inside, 200);
  EXPECT_GT(outside, 200);
}

TEST_F(MeshQueryIco, InsideAgreesWithPlanes) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.2 * kR, 1.2 * kR);
  int checked = 0;
  for (int i = 0; i < 3000; ++i) {
    const Vec3d p(u(rng), u(rng), u(rng));
    const double m = planes.maxPlane(p);
    if (std::abs(m) < 1e-9) continue;
    EXPECT_EQ(query.inside(p), m < 0) << p.transpose();
    ++checked;
  }
  EXPECT_GT(checked, 2900);
  // Points exactly on vertex directions, where rays can pass through vertices and edges.
  for (const Vec3d& v : mesh.vertices) {
    EXPECT_TRUE(query.inside(0.5 * v));
    EXPECT_FALSE(query.inside(1.5 * v));
  }
}

TEST_F(MeshQueryIco, RayHitIsTheFirstPlaneCrossing) {
  std::mt19937 rng(3);
  std::normal_distribution<double> g;
  for (int i = 0; i < 200; ++i) {
    const Vec3d dir = Vec3d(g(rng), g(rng), g(rng)) * 3.0;  // not unit: t is in units of |d|
    const Vec3d o(0.1, -0.2, 0.3);
    double truth = kInf;
    for (size_t f = 0; f < planes.n.size(); ++f) {
      const double nd = planes.n[f].dot(dir);
      if (nd > 0) truth = std::min(truth, (planes.h[f] - planes.n[f].dot(o)) / nd);
    }
    EXPECT_NEAR(query.rayHit(o, dir), truth, 1e-9 * truth);
    // From outside, pointing away: no hit.
    EXPECT_EQ(query.rayHit(dir.normalized() * 2 * kR, dir), kInf);
  }
  // From outside toward the centre: hits the near side.
  EXPECT_NEAR(query.rayHit(Vec3d(0, 0, 30), Vec3d(0, 0, -1)), 30 - kR, kR - planes.inradius());
  EXPECT_EQ(query.rayHit(Vec3d::Zero(), Vec3d::Zero()), kInf);
}

TEST_F(MeshQueryIco, ConcurrentQueriesMatchSerial) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.5 * kR, 1.5 * kR);
  std::vector<Vec3d> pts(4000);
  for (auto& p : pts) p = Vec3d(u(rng), u(rng), u(rng));
  std::vector<double> serial(pts.size()), parallel(pts.size());
  MeshQuery fresh(mesh);  // never queried before the threads start
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (size_t i = t; i < pts.size(); i += 4) parallel[i] = fresh.signedDistance(pts[i]);
    });
  }
  for (auto& th : threads) th.join();
  for (size_t i = 0; i < pts.size(); ++i) serial[i] = query.signedDistance(pts[i]);
  EXPECT_EQ(serial, parallel);
}

TEST(MeshQuery, CubeAxisAlignedPoints) {
  const Mesh cube = unitCube();
  MeshQuery q(cube);
  // Grid points line up with edges and face diagonals, the hard case for ray parity.
  for (int i = 0; i <= 8; ++i) {
    for (int j = 0; j <= 8; ++j) {
      for (int k = 0; k <= 8; ++k) {
        const Vec3d p = Vec3d(i, j, k) / 4.0 - Vec3d::Constant(0.5);  // -0.5 .. 1.5
        const bool in = (p.array() > 0).all() && (p.array() < 1).all();
        const bool onSurface = !in && (p.array() >= 0).all() && (p.array() <= 1).all();
        if (onSurface) {
          EXPECT_NEAR(q.signedDistance(p), 0.0, 1e-12);
          continue;
        }
        EXPECT_EQ(q.inside(p), in) << p.transpose();
        const Vec3d c = p.cwiseMax(Vec3d::Zero()).cwiseMin(Vec3d::Ones());
        const double box =
            in ? -std::min({p.x(), p.y(), p.z(), 1 - p.x(), 1 - p.y(), 1 - p.z()}) : (p - c).norm();
        EXPECT_NEAR(q.signedDistance(p), box, 1e-12) << p.transpose();
      }
    }
  }
}

TEST(MeshQuery, EmptyMeshIsRefused) {
  EXPECT_THROW(MeshQuery{Mesh{}}, InputError);
  const Mesh cube = unitCube();
  MeshQuery a(cube);
  MeshQuery b = std::move(a);
  EXPECT_NEAR(b.signedDistance(Vec3d(0.5, 0.5, 0.5)), -0.5, 1e-12);
}

}  // namespace
}  // namespace voxcam
