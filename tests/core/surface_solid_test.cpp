// core/surface_solid.h: an open height-field surface closed into the solid below it (issue 23,
// item 3), checked against closed-form volumes and the mesh checks.
#include "core/surface_solid.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <functional>

#include "core/errors.h"
#include "core/mesh_check.h"

using namespace voxcam;

namespace {

// z = f(x, y) sampled on an nx × ny grid over [0, w] × [0, h], two triangles per cell, facing up.
Mesh heightField(int nx, int ny, double w, double h,
                 const std::function<double(double, double)>& f) {
  Mesh m;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      const double x = w * i / nx, y = h * j / ny;
      m.vertices.emplace_back(x, y, f(x, y));
    }
  auto id = [&](int i, int j) { return j * (nx + 1) + i; };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      m.triangles.emplace_back(id(i, j), id(i + 1, j), id(i + 1, j + 1));
      m.triangles.emplace_back(id(i, j), id(i + 1, j + 1), id(i, j + 1));
    }
  return m;
}

Mesh flipped(Mesh m) {
  for (auto& t : m.triangles) std::swap(t[1], t[2]);
  return m;
}

void expectClosedSolid(const Mesh& m) {
  MeshCheckOptions o;
  o.selfIntersections = false;
  const MeshReport r = checkMesh(m, o);
  EXPECT_TRUE(r.closed()) << r.summary();
  EXPECT_GT(m.volume(), 0);
}

}  // namespace

TEST(SurfaceSolid, InclinedPlaneHasTheExactVolume) {
  // ∫∫ (2 + 0.1x + 0.05y) over 10 × 8 = 160 + 40 + 16 = 216 (exact: the mesh is the plane).
  const Mesh s =
      heightField(10, 8, 10, 8, [](double x, double y) { return 2 + 0.1 * x + 0.05 * y; });
  ASSERT_TRUE(isHeightFieldSurface(s));
  const Mesh solid = solidBelowSurface(s, 0.0, "plane.stl");
  expectClosedSolid(solid);
  EXPECT_NEAR(solid.volume(), 216.0, 1e-9);
  // Bottom 1 mm lower: + 80 mm³.
  EXPECT_NEAR(solidBelowSurface(s, -1.0, "plane.stl").volume(), 296.0, 1e-9);
}

TEST(SurfaceSolid, ADownFacingSurfaceIsFlippedFirst) {
  const Mesh s = flipped(heightField(6, 5, 6, 5, [](double x, double) { return 1 + 0.5 * x; }));
  ASSERT_TRUE(isHeightFieldSurface(s));
  const Mesh solid = solidBelowSurface(s, 0.0, "down.stl");
  expectClosedSolid(solid);
  EXPECT_NEAR(solid.volume(), 30 + 0.5 * 18 * 5, 1e-9);  // ∫∫ 1 + 0.5x over 6 × 5 = 30 + 45
}

TEST(SurfaceSolid, AWavySurfaceClosesWatertight) {
  const Mesh s = heightField(
      40, 30, 20, 15, [](double x, double y) { return 5 + std::sin(0.7 * x) * std::cos(0.5 * y); });
  const Mesh solid = solidBelowSurface(s, -2.0, "wave.stl");
  expectClosedSolid(solid);
  // Between the bounds of the top: 300·(4 + 5 ± 1) mm³.
  EXPECT_GT(solid.volume(), 300 * 6.0);
  EXPECT_LT(solid.volume(), 300 * 8.0);
}

TEST(SurfaceSolid, RefusesWhatIsNotAHeightField) {
  std::string why;
  // A closed box: no boundary.
  Mesh box = solidBelowSurface(heightField(2, 2, 1, 1, [](double, double) { return 1.0; }), 0, "b");
  EXPECT_FALSE(isHeightFieldSurface(box, &why));
  EXPECT_NE(why.find("no boundary"), std::string::npos) << why;
  // An overhang: a strip from x 0 to 2 at z 0 that folds back over itself to x 1 at z 1,
  // consistently wound, so its second half faces down.
  Mesh fold;
  const double px[3] = {0, 2, 1}, pz[3] = {0, 0, 1};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 2; ++j) fold.vertices.emplace_back(px[i], j, pz[i]);
  for (int i = 0; i < 2; ++i) {
    fold.triangles.emplace_back(2 * i, 2 * i + 2, 2 * i + 3);
    fold.triangles.emplace_back(2 * i, 2 * i + 3, 2 * i + 1);
  }
  EXPECT_FALSE(isHeightFieldSurface(fold, &why));
  EXPECT_NE(why.find("faces down"), std::string::npos) << why;
  try {
    solidBelowSurface(fold, 0, "fold.stl");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not single-valued in Z"), std::string::npos);
    EXPECT_NE(e.line().find("fold.stl"), std::string::npos);
  }
  // A bottom above the surface's lowest point.
  const Mesh s = heightField(2, 2, 1, 1, [](double x, double) { return x; });
  EXPECT_THROW(solidBelowSurface(s, 0.5, "s"), InputError);
}

TEST(SurfaceSolid, RefusesVerticalFacesAndOverlapsInPlan) {
  std::string why;
  // An open box (a cube without its top): its sides are vertical.
  Mesh box = solidBelowSurface(heightField(1, 1, 2, 2, [](double, double) { return 1.0; }), 0, "b");
  Mesh open = box;
  // The solid interleaves each top triangle with its bottom copy: drop the two tops.
  open.triangles.erase(open.triangles.begin() + 2);
  open.triangles.erase(open.triangles.begin());
  EXPECT_FALSE(isHeightFieldSurface(open, &why));
  // Two sheets at different heights over the same square: each faces up, together not
  // single-valued.
  Mesh two = heightField(2, 2, 1, 1, [](double, double) { return 1.0; });
  const Mesh upper = heightField(2, 2, 1, 1, [](double, double) { return 2.0; });
  const int n = int(two.vertices.size());
  for (const Vec3d& v : upper.vertices) two.vertices.push_back(v);
  for (const auto& t : upper.triangles) two.triangles.emplace_back(t[0] + n, t[1] + n, t[2] + n);
  EXPECT_FALSE(isHeightFieldSurface(two, &why));
  EXPECT_NE(why.find("overlapping"), std::string::npos) << why;
}

TEST(SurfaceSolid, CorpusCarpetIsAHeightField) {
  // OpenCAMLib's carpet2.stl: an open freeform surface exported without sides (252 boundary
  // edges, all normals up); read in place, never copied.
  const std::string path = std::string(VOXCAM_CORPUS) + "/stl/carpet2.stl";
  if (!std::ifstream(path)) GTEST_SKIP() << "corpus absent: " << path;
  const Mesh s = loadMesh(path);
  std::string why;
  ASSERT_TRUE(isHeightFieldSurface(s, &why)) << why;
  const Aabb b = s.bounds();
  const Mesh solid = solidBelowSurface(s, b.min.z() - 1, path);
  expectClosedSolid(solid);
  // Between the footprint's area times the lowest and the highest top above the bottom.
  const double footprint = (b.max.x() - b.min.x()) * (b.max.y() - b.min.y());
  EXPECT_GT(solid.volume(), 0.5 * footprint * 1.0);
  EXPECT_LT(solid.volume(), footprint * (b.max.z() - b.min.z() + 1));
}
