#include "core/mesh_check.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "core/errors.h"
#include "core/mesh_test_util.h"

namespace voxcam {
namespace {

using testing::icosphere;
using testing::unitCube;

Mesh reversed(Mesh m) {
  for (auto& t : m.triangles) std::swap(t[1], t[2]);
  return m;
}

// Appends b to a (separate vertices: a second shell).
Mesh joined(Mesh a, const Mesh& b) {
  const int base = static_cast<int>(a.vertices.size());
  a.vertices.insert(a.vertices.end(), b.vertices.begin(), b.vertices.end());
  for (const auto& t : b.triangles) a.triangles.push_back(t + Eigen::Vector3i::Constant(base));
  return a;
}

Mesh scaled(Mesh m, double s, const Vec3d& offset) {
  for (auto& v : m.vertices) v = v * s + offset;
  return m;
}

bool hasProblem(const MeshReport& r, const std::string& text) {
  for (const auto& p : r.problems()) {
    if (p.find(text) != std::string::npos) return true;
  }
  return false;
}

TEST(MeshCheck, CleanSolidsAreValid) {
  for (const Mesh& m : {unitCube(), icosphere(10, 3)}) {
    const MeshReport r = checkMesh(m);
    EXPECT_TRUE(r.valid()) << r.summary();
    EXPECT_TRUE(r.problems().empty());
    EXPECT_TRUE(r.closed());
    EXPECT_EQ(r.triangles, m.size());
    EXPECT_EQ(r.vertices, m.vertices.size());
    EXPECT_NEAR(r.volume, m.volume(), 1e-12 * m.volume());
    EXPECT_NE(r.summary().find("valid closed solid"), std::string::npos) << r.summary();
  }
}

TEST(MeshCheck, HoleIsReportedWithItsBoundaryEdges) {
  Mesh cube = unitCube();
  cube.triangles.erase(cube.triangles.begin(), cube.triangles.begin() + 2);  // the z = 0 square
  MeshReport r = checkMesh(cube);
  EXPECT_EQ(r.boundaryEdges, 4u);
  EXPECT_FALSE(r.closed());
  EXPECT_FALSE(r.valid());
  EXPECT_TRUE(hasProblem(r, "mesh is open: 4 boundary edges (holes)")) << r.summary();

  Mesh sphere = icosphere(10, 2);
  sphere.triangles.erase(sphere.triangles.begin() + 7);
  r = checkMesh(sphere);
  EXPECT_EQ(r.boundaryEdges, 3u);
  EXPECT_EQ(r.inconsistentEdges, 0u);
  EXPECT_FALSE(r.insideOut);
  // Repair does not fill holes.
  repairMesh(sphere);
  EXPECT_EQ(checkMesh(sphere).boundaryEdges, 3u);
}

TEST(MeshCheck, FlippedFaceIsInconsistentAndRepaired) {
  Mesh m = icosphere(10, 2);
  std::swap(m.triangles[0][1], m.triangles[0][2]);
  MeshReport r = checkMesh(m);
  EXPECT_EQ(r.inconsistentEdges, 3u);
  EXPECT_EQ(r.boundaryEdges, 0u);
  EXPECT_FALSE(r.insideOut);
  EXPECT_FALSE(r.valid());
  EXPECT_TRUE(hasProblem(r, "orientation is inconsistent: 3 edges")) << r.summary();
  const RepairResult fix = repairMesh(m);
  EXPECT_EQ(fix.flippedFaces, 1u);
  EXPECT_FALSE(fix.reversedWhole);
  r = checkMesh(m);
  EXPECT_TRUE(r.valid()) << r.summary();
  EXPECT_NEAR(m.volume(), icosphere(10, 2).volume(), 1e-9);
}

TEST(MeshCheck, InsideOutIsReportedAndRepaired) {
  Mesh m = reversed(unitCube());
  MeshReport r = checkMesh(m);
  EXPECT_TRUE(r.insideOut);
  EXPECT_TRUE(r.closed());
  EXPECT_EQ(r.inconsistentEdges, 0u);
  EXPECT_NEAR(r.volume, -1.0, 1e-12);
  EXPECT_FALSE(r.valid());
  EXPECT_TRUE(hasProblem(r, "mesh is inside-out")) << r.summary();
  const RepairResult fix = repairMesh(m);
  EXPECT_TRUE(fix.reversedWhole);
  EXPECT_EQ(fix.flippedFaces, 12u);
  EXPECT_NEAR(m.volume(), 1.0, 1e-12);
  EXPECT_TRUE(checkMesh(m).valid());
}

TEST(MeshCheck, RepairOrientsEachShellOnItsOwn) {
  // Two separate spheres, the second wound inward: only its faces are flipped.
  const Mesh a = icosphere(1, 1);
  Mesh m = joined(a, reversed(scaled(a, 1, Vec3d(5, 0, 0))));
  const RepairResult fix = repairMesh(m);
  EXPECT_EQ(fix.flippedFaces, a.size());
  EXPECT_FALSE(fix.reversedWhole);
  EXPECT_NEAR(m.volume(), 2 * a.volume(), 1e-12);
  EXPECT_TRUE(checkMesh(m).valid());
}

TEST(MeshCheck, CavityShellStaysInward) {
  // A hollow cube: outer side 3 outward, inner unit cube facing into the cavity.
  const Mesh outer = scaled(unitCube(), 3, Vec3d::Zero());
  const Mesh innerOut = scaled(unitCube(), 1, Vec3d(1, 1, 1));
  Mesh hollow = joined(outer, reversed(innerOut));
  MeshReport r = checkMesh(hollow);
  EXPECT_TRUE(r.valid()) << r.summary();
  EXPECT_NEAR(r.volume, 26.0, 1e-12);
  EXPECT_EQ(repairMesh(hollow).flippedFaces, 0u);
  // Wound the wrong way, the cavity is flipped to face inward.
  Mesh wrong = joined(outer, innerOut);
  const RepairResult fix = repairMesh(wrong);
  EXPECT_EQ(fix.flippedFaces, 12u);
  EXPECT_NEAR(wrong.volume(), 26.0, 1e-12);
}

TEST(MeshCheck, DuplicateAndDegenerateFacesAreRemoved) {
  Mesh m = unitCube();
  const Eigen::Vector3i t0 = m.triangles[0], t5 = m.triangles[5];
  m.triangles.emplace_back(t0[1], t0[2], t0[0]);  // same face, rotated
  m.triangles.emplace_back(t5[0], t5[2], t5[1]);  // same vertices, opposite winding
  MeshReport r = checkMesh(m);
  EXPECT_EQ(r.duplicateFaces, 2u);
  EXPECT_GT(r.nonManifoldEdges, 0u);
  EXPECT_TRUE(hasProblem(r, "2 duplicate faces")) << r.summary();

  m.vertices.push_back(Vec3d(0.5, 0, 0));  // midpoint of the edge 0-1
  const int mid = static_cast<int>(m.vertices.size()) - 1;
  m.triangles.emplace_back(0, mid, 1);  // zero area
  m.triangles.emplace_back(3, 3, 7);    // repeated vertex
  r = checkMesh(m);
  EXPECT_EQ(r.degenerateFaces, 2u);
  EXPECT_TRUE(hasProblem(r, "2 degenerate faces")) << r.summary();

  const RepairResult fix = repairMesh(m);
  EXPECT_EQ(fix.removedDuplicates, 2u);
  EXPECT_EQ(fix.removedDegenerate, 2u);
  EXPECT_EQ(fix.flippedFaces, 0u);
  EXPECT_EQ(m.size(), 12u);
  r = checkMesh(m);
  EXPECT_TRUE(r.valid()) << r.summary();
  EXPECT_NEAR(r.volume, 1.0, 1e-12);
}

TEST(MeshCheck, SliverClosingACrackIsReplacedBySplit) {
  // The cube's top edge 4-5 gets a vertex m in the middle on the y = 0 side only: the y = 0
  // face is (4, m, 5)-split, the top face is not, and a zero-area sliver closes the crack.
  Mesh m = unitCube();
  m.vertices.push_back(Vec3d(0.5, 0, 1));
  const int mid = static_cast<int>(m.vertices.size()) - 1;
  // y = 0 face triangles are (0, 1, 5) and (0, 5, 4): split (0, 5, 4) at m on edge 5-4.
  ASSERT_EQ(m.triangles[4], Eigen::Vector3i(0, 1, 5));
  ASSERT_EQ(m.triangles[5], Eigen::Vector3i(0, 5, 4));
  m.triangles[5] = Eigen::Vector3i(0, 5, mid);
  m.triangles.emplace_back(0, mid, 4);
  m.triangles.emplace_back(4, mid, 5);  // the sliver, wound like the top face's neighbour
  MeshReport r = checkMesh(m);
  EXPECT_EQ(r.degenerateFaces, 1u);
  EXPECT_EQ(r.boundaryEdges, 3u);  // a zero-area face closes nothing
  const RepairResult fix = repairMesh(m);
  EXPECT_EQ(fix.removedDegenerate, 1u);
  EXPECT_EQ(fix.splitFaces, 1u);
  r = checkMesh(m);
  EXPECT_TRUE(r.valid()) << r.summary();
  EXPECT_EQ(m.size(), 14u);
  EXPECT_NEAR(r.volume, 1.0, 1e-12);
  EXPECT_NEAR(r.area, 6.0, 1e-12);
}

TEST(MeshCheck, OverlappingCubesSelfIntersect) {
  const Mesh overlap = joined(unitCube(), unitCube(Vec3d(0.5, 0.5, 0.5)));
  MeshReport r = checkMesh(overlap);
  EXPECT_GT(r.selfIntersections, 0u);
  EXPECT_TRUE(r.closed());
  EXPECT_FALSE(r.valid());
  EXPECT_TRUE(hasProblem(r, "self-intersects")) << r.summary();
  MeshCheckOptions fast;
  fast.selfIntersections = false;
  EXPECT_EQ(checkMesh(overlap, fast).selfIntersections, 0u);
  // Apart, the same two cubes are a valid two-shell solid.
  r = checkMesh(joined(unitCube(), unitCube(Vec3d(1.5, 0, 0))));
  EXPECT_EQ(r.selfIntersections, 0u);
  EXPECT_TRUE(r.valid()) << r.summary();
}

// Real files of the corpus (SOURCES.md says what each is).
std::string corpusStl(const std::string& name) {
  return std::string(VOXCAM_CORPUS) + "/stl/" + name;
}

TEST(MeshCheck, CorpusGoodPartsAreValid) {
  for (const char* name : {"wheel_in_box.stl", "sphere_on_plate.stl"}) {
    const std::string path = corpusStl(name);
    if (!std::filesystem::exists(path)) GTEST_SKIP() << "corpus absent: " << path;
    const MeshReport r = checkMesh(loadMesh(path));
    EXPECT_TRUE(r.valid()) << name << "\n" << r.summary();
  }
  const std::string wheel = corpusStl("wheel_in_box.stl");
  const Mesh m = loadMesh(wheel);
  EXPECT_EQ(m.size(), 6102u);
  EXPECT_NEAR(m.volume(), 929792, 1.0);  // SOURCES.md
}

TEST(MeshCheck, CorpusBeetIsInsideOut) {
  const std::string path = corpusStl("beet_mm.stl");
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "corpus absent: " << path;
  Mesh m = loadMesh(path);
  MeshReport r = checkMesh(m);
  EXPECT_TRUE(r.insideOut) << r.summary();
  EXPECT_EQ(r.boundaryEdges, 3u);
  EXPECT_EQ(r.degenerateFaces, 1u);
  EXPECT_NEAR(r.volume, -1408, 1.0);
  EXPECT_TRUE(hasProblem(r, "mesh is inside-out"));
  const RepairResult fix = repairMesh(m);
  EXPECT_TRUE(fix.reversedWhole);
  EXPECT_EQ(fix.removedDegenerate, 1u);
  EXPECT_EQ(fix.splitFaces, 1u);  // the sliver closed a T-junction crack: closed after repair
  r = checkMesh(m);
  EXPECT_FALSE(r.insideOut);
  EXPECT_EQ(r.boundaryEdges, 0u);
  EXPECT_EQ(r.inconsistentEdges, 0u);
  EXPECT_NEAR(r.volume, 1408, 1.0);
}

TEST(MeshCheck, CorpusMountRushIsOpenAndNonManifold) {
  const std::string path = corpusStl("mount_rush.stl");
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "corpus absent: " << path;
  const MeshReport r = checkMesh(loadMesh(path));
  EXPECT_EQ(r.boundaryEdges, 862u);
  EXPECT_EQ(r.nonManifoldEdges, 1645u);
  EXPECT_GT(r.inconsistentEdges, 0u);
  EXPECT_FALSE(r.valid());
  EXPECT_TRUE(hasProblem(r, "mesh is open: 862 boundary edges"));
  EXPECT_TRUE(hasProblem(r, "non-manifold: 1645 edges"));
}

TEST(MeshCheck, CorpusDoubledSphereIsRepaired) {
  const std::string path = corpusStl("30sphere.stl");
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "corpus absent: " << path;
  Mesh m = loadMesh(path);
  MeshReport r = checkMesh(m, {false});
  EXPECT_EQ(r.duplicateFaces, 3604u);
  EXPECT_EQ(r.nonManifoldEdges, 5406u);
  EXPECT_EQ(repairMesh(m).removedDuplicates, 3604u);
  r = checkMesh(m);
  EXPECT_TRUE(r.valid()) << r.summary();
  // Ø60 sphere, faceted: a little under 4/3 π 30³.
  const double ball = 4.0 / 3.0 * kPi * 27000.0;
  EXPECT_LT(r.volume, ball);
  EXPECT_GT(r.volume, 0.98 * ball);
}

}  // namespace
}  // namespace voxcam
