// Voxelizer against CGAL's exact signed distance (core/mesh_query.h) on generated closed meshes.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <random>

#include "core/errors.h"
#include "core/mesh_query.h"
#include "core/voxelize.h"
#include "planner/machining_plane.h"
#include "planner/raycast_impl.h"
#include "planner/test_parts.h"

using namespace voxcam;
using namespace voxcam::planner;

namespace {

// Max |grid distance − CGAL distance| over random points within the ramp of the surface, and the
// count of sign disagreements at voxel centres farther than one voxel from the surface.
struct Cmp {
  double maxErr = 0;
  int signErrors = 0;
  int samples = 0;
};

Cmp compare(const SdfGrid& g, const Mesh& m, int n, uint32_t seed) {
  MeshQuery q(m);
  std::mt19937 rng(seed);
  const Aabb b = m.bounds().grown(g.spec().voxel * 2);
  std::uniform_real_distribution<double> ux(b.min.x(), b.max.x()), uy(b.min.y(), b.max.y()),
      uz(b.min.z(), b.max.z());
  const double w = g.spec().rampHalfWidth();
  Cmp c;
  while (c.samples < n) {
    const Vec3d p(ux(rng), uy(rng), uz(rng));
    const double d = q.signedDistance(p);
    if (std::abs(d) < 0.8 * w) {
      c.maxErr = std::max(c.maxErr, std::abs(g.distance(p) - d));
      ++c.samples;
    } else if (std::abs(d) > g.spec().voxel) {
      if ((g.distance(p) < 0) != (d < 0)) ++c.signErrors;
    }
  }
  return c;
}

}  // namespace

TEST(Voxelize, SphereNarrowBandMatchesCgal) {
  const Mesh m = sphereMesh(Vec3d(0.3, -0.2, 0.1), 5.0, 48, 96);
  VoxelizeOptions o;
  o.voxel = 0.25;
  const SdfGrid g = voxelize(m, o);
  const Cmp c = compare(g, m, 3000, 1);
  std::printf("sphere r5 at 0.25 mm: max |distance - CGAL| %.5f mm over %d points\n", c.maxErr, c.samples);
  // Quantisation w/128 = voxel/64 plus the trilinear error of a curved distance field
  // (≈ voxel²/(8R) = 0.0016 mm): well under a tenth of a voxel.
  // (Trilinear samples near the band's edge see clamped neighbours, hence 0.1 voxel here.)
  EXPECT_LT(c.maxErr, 0.1 * o.voxel);
  EXPECT_EQ(c.signErrors, 0);
  // At voxel centres the byte is the exact distance encoded: SdfGrid::encode(CGAL distance), off
  // by one only at a rounding tie.
  MeshQuery q(m);
  const GridSpec& s = g.spec();
  const double w = s.rampHalfWidth();
  int n = 0, off = 0, worst = 0;
  for (int k = 0; k < s.dims.z(); k += 3)
    for (int j = 0; j < s.dims.y(); j += 2)
      for (int i = 0; i < s.dims.x(); ++i) {
        const Vec3d p = s.worldOf(Vec3d(i, j, k));
        const double d = q.signedDistance(p);
        if (std::abs(d) > 1.5 * w) continue;
        const int diff = std::abs(int(g.get(i, j, k)) - int(SdfGrid::encode(d, w)));
        worst = std::max(worst, diff);
        off += diff != 0;
        ++n;
      }
  ASSERT_GT(n, 1000);
  EXPECT_LE(worst, 1);
  EXPECT_LE(off, n / 1000);
}

TEST(Voxelize, BoxOnVoxelCentresKeepsSigns) {
  // Faces and edges exactly on voxel-centre columns exercise the crossing tie rule.
  const Mesh m = boxMesh(Aabb{Vec3d(0, 0, 0), Vec3d(4, 3, 2)});
  VoxelizeOptions o;
  o.voxel = 0.5;
  o.margin = 1.0;  // origin −1: box faces sit on voxel centres
  const SdfGrid g = voxelize(m, o);
  MeshQuery q(m);
  const GridSpec& s = g.spec();
  int wrong = 0;
  for (int k = 0; k < s.dims.z(); ++k)
    for (int j = 0; j < s.dims.y(); ++j)
      for (int i = 0; i < s.dims.x(); ++i) {
        const Vec3d p = s.worldOf(Vec3d(i, j, k));
        const double d = q.signedDistance(p);
        const double gd = SdfGrid::decode(g.get(i, j, k), s.rampHalfWidth());
        if (std::abs(std::clamp(d, -s.rampHalfWidth(), s.rampHalfWidth()) - gd) >
            s.rampHalfWidth() / 128 + 1e-9)
          ++wrong;
      }
  EXPECT_EQ(wrong, 0);
}

TEST(Voxelize, SupersampleAgreesOnTheSurface) {
  const Mesh m = sphereMesh(Vec3d(0, 0, 0), 4.0, 32, 64);
  VoxelizeOptions a, b;
  a.voxel = b.voxel = 0.25;
  b.method = VoxelizeMethod::Supersample;
  const SdfGrid ga = voxelize(m, a), gb = voxelize(m, b);
  // The two 128 levels along rays from the centre: the paper's inside fraction of 8³ samples
  // places the surface within a fraction of a voxel of the exact one.
  double maxDiff = 0;
  for (int k = 0; k < 200; ++k) {
    const double th = std::acos(1 - 2 * (k + 0.5) / 200), ph = k * 2.39996;
    const Vec3d dir(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th));
    const auto ta = ga.raycast(dir * 6, -dir, 6), tb = gb.raycast(dir * 6, -dir, 6);
    ASSERT_TRUE(ta && tb);
    maxDiff = std::max(maxDiff, std::abs(*ta - *tb));
    // And both near the true sphere (the mesh is a polygon of 64 segments: sagitta 0.005 mm).
    EXPECT_NEAR(6 - *ta, 4.0, 0.03);
    EXPECT_NEAR(6 - *tb, 4.0, 0.25 * a.voxel);
  }
  std::printf("exact vs paper 128-level along 200 rays: max %.5f mm\n", maxDiff);
  EXPECT_LT(maxDiff, 0.25 * a.voxel);
}

TEST(Voxelize, RefusesOpenMesh) {
  Mesh m = boxMesh(Aabb{Vec3d(0, 0, 0), Vec3d(1, 1, 1)});
  m.triangles.pop_back();
  VoxelizeOptions o;
  o.voxel = 0.1;
  try {
    voxelize(m, o);
    FAIL() << "open mesh accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not closed"), std::string::npos);
  }
  EXPECT_EQ(countOpenEdges(m).boundary, 3u);
}

TEST(Voxelize, HeightFieldMatchesAnalyticTop) {
  auto f = [](double x, double y) { return 2.0 + 0.5 * std::sin(x / 2) * std::cos(y / 3); };
  const Mesh m = heightFieldMesh(f, 0, 10, 0, 10, 100, 100, 0.0);
  VoxelizeOptions o;
  o.voxel = 0.2;
  const SdfGrid g = voxelize(m, o);
  for (double x = 1; x < 9; x += 0.77)
    for (double y = 1; y < 9; y += 0.63) {
      const auto t = g.raycast(Vec3d(x, y, 5), Vec3d(0, 0, -1), 5);
      ASSERT_TRUE(t);
      EXPECT_NEAR(5 - *t, f(x, y), 0.01) << x << "," << y;
    }
}

// The host cast starts each ray just above its stencil's highest non-zero voxel (a finer skip
// table than the CUDA kernel's brick tops, machining_plane.cpp): the heights are castDown's, bit
// for bit, on a part with walls, overhang-free steps, a plane below zTop and rays past the grid.
TEST(Raycast, HostSkipTableGivesCastDownsHeights) {
  auto f = [](double x, double y) {
    return 2.0 + 0.8 * std::sin(x / 1.3) * std::cos(y / 2.1) + (x > 6 ? 1.5 : 0.0) + (y > 7 ? -1.0 : 0.0);
  };
  const Mesh m = heightFieldMesh(f, 0, 10, 0, 10, 120, 120, 0.0);
  VoxelizeOptions o;
  o.voxel = 0.13;
  const SdfGrid g = voxelize(m, o);
  const SdfGridView v = g.view();
  const std::vector<int> top = topBricks(g);
  for (double zTopOffset : {1.0, -1.2}) {  // above everything; below the part's top
    MachiningPlane plane = MachiningPlane::above(m.bounds(), 1.0, 1.5);
    plane.p0.z() = m.bounds().max.z() + zTopOffset;
    const HeightMap layout = rayGrid(plane, 0.071);
    for (double depth : {-1.0, 2.5}) {
      RaycastOptions ro;
      ro.maxDepth = depth;
      const HeightMap h = castHeightMap(g, plane, layout, ro);
      const double zTop = plane.p0.z();
      const double zBottom = depth >= 0 ? zTop - depth : g.spec().origin.z() - g.spec().voxel;
      size_t hits = 0;
      for (int j = 0; j < h.ny; ++j)
        for (int i = 0; i < h.nx; ++i) {
          const Vec2d p = h.position(i, j);
          const float want = detail::castDown(v, top.data(), p.x(), p.y(), zTop, zBottom);
          const float got = h.at(i, j);
          ASSERT_EQ(std::memcmp(&want, &got, sizeof(float)), 0) << i << "," << j << " " << want << " " << got;
          hits += !std::isnan(got);
        }
      EXPECT_GT(hits, size_t(h.nx) * size_t(h.ny) / 8);
    }
  }
}
