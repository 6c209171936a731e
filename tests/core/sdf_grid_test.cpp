#include "core/sdf_grid.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <string>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "core/errors.h"
#include "core/memory.h"

namespace voxcam {
namespace {

struct Sphere {
  Vec3d c;
  double r;
  double operator()(const Vec3d& p) const { return (p - c).norm() - r; }
};

struct Box {
  Vec3d c, h;  // centre, half extents
  double operator()(const Vec3d& p) const {
    const Vec3d q = (p - c).cwiseAbs() - h;
    return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
  }
  // Distance from surface point p to the nearest edge of the box (in-face distance).
  double edgeDistance(const Vec3d& p) const {
    const Vec3d q = h - (p - c).cwiseAbs();  // >= 0 inside, per axis distance to the face plane
    // On a face one coordinate of q is ~0; the distance to the face's edges is the smaller other.
    int face = 0;
    q.cwiseAbs().minCoeff(&face);
    double e = kInf;
    for (int a = 0; a < 3; ++a)
      if (a != face) e = std::min(e, std::abs(q[a]));
    return e;
  }
};

Vec3d randomUnit(std::mt19937& rng) {
  std::normal_distribution<double> n;
  Vec3d v;
  do v = Vec3d(n(rng), n(rng), n(rng));
  while (v.norm() < 1e-6);
  return v.normalized();
}

Vec3d randomInBall(std::mt19937& rng, double r) {
  std::uniform_real_distribution<double> u(-1, 1);
  Vec3d v;
  do v = Vec3d(u(rng), u(rng), u(rng));
  while (v.norm() > 1);
  return r * v;
}

// The sphere of the accuracy tests: radius ~20 voxels, centre off the voxel lattice.
const double kV = 0.25;
const Sphere kSphere{Vec3d(0.031, -0.017, 0.043), 5.07};

SdfGrid sphereGrid(const Sphere& s, double v) {
  Aabb box;
  box.extend(s.c - Vec3d::Constant(s.r));
  box.extend(s.c + Vec3d::Constant(s.r));
  return SdfGrid::fromSdf(GridSpec::covering(box, v, 3 * v), s);
}

TEST(SdfGrid, EncodeDecodeRoundTripWithinHalfAStep) {
  const double w = 0.5;
  const double step = w / 128;
  double worst = 0;
  for (int i = -1000; i <= 1000; ++i) {
    const double d = w * 127.0 / 128.0 * i / 1000.0;  // the representable range
    worst = std::max(worst, std::abs(SdfGrid::decode(SdfGrid::encode(d, w), w) - d));
  }
  EXPECT_LE(worst, 0.5 * step + 1e-12);
  EXPECT_GT(worst, 0.4 * step);  // the quantisation is really to w/128
  EXPECT_EQ(SdfGrid::encode(0, w), 128);
  EXPECT_EQ(SdfGrid::encode(2 * w, w), 0);
  EXPECT_EQ(SdfGrid::encode(-2 * w, w), 255);
  EXPECT_EQ(SdfGrid::encode(std::nan(""), w), 0);
  EXPECT_DOUBLE_EQ(SdfGrid::decode(0, w), w);
  EXPECT_DOUBLE_EQ(SdfGrid::decode(128, w), 0);
}

TEST(SdfGrid, SphereRaycastWithinFiveHundredthsOfAVoxel) {
  const SdfGrid g = sphereGrid(kSphere, kV);
  std::mt19937 rng(7);
  double worst = 0;
  int hits = 0;
  for (int n = 0; n < 3000; ++n) {
    Vec3d o, target;
    if (n % 3 == 2) {  // from inside outwards
      o = kSphere.c + randomInBall(rng, 0.7 * kSphere.r);
      target = o + randomUnit(rng);
    } else {  // from outside the grid inwards
      o = kSphere.c + (kSphere.r + 4.0) * randomUnit(rng);
      target = kSphere.c + randomInBall(rng, 0.5 * kSphere.r);
    }
    const Vec3d dir = (target - o).normalized();
    const auto t = g.raycast(o, dir, 30.0);
    ASSERT_TRUE(t.has_value()) << "ray " << n;
    if (n % 3 != 2) {  // the first crossing is the entry, not the exit
      const Vec3d oc = o - kSphere.c;
      const double bq = oc.dot(dir),
                   tEntry = -bq - std::sqrt(bq * bq - oc.squaredNorm() + kSphere.r * kSphere.r);
      ASSERT_LT(std::abs(*t - tEntry), kV) << "ray " << n;
    }
    ++hits;
    worst = std::max(worst, std::abs(kSphere(o + *t * dir)));
  }
  RecordProperty("max_error_voxels", std::to_string(worst / kV));
  std::printf("sphere raycast: %d hits, max error %.4f voxel\n", hits, worst / kV);
  EXPECT_LT(worst, 0.05 * kV);
}

TEST(SdfGrid, SphereDistanceZeroCrossingAndRampValues) {
  const SdfGrid g = sphereGrid(kSphere, kV);
  std::mt19937 rng(11);
  double worstCross = 0, worstRamp = 0;
  for (int n = 0; n < 1000; ++n) {
    // A line through the sphere: from outside the grid towards a point near the centre, scanned
    // with distance() only (independent of raycast's marching).
    const Vec3d o = kSphere.c + (kSphere.r + 3.0) * randomUnit(rng);
    const Vec3d dir = (kSphere.c + randomInBall(rng, 0.5 * kSphere.r) - o).normalized();
    double a = 0, da = g.distance(o);
    ASSERT_GT(da, 0);
    double b = a;
    for (;; a = b) {
      b = a + 0.1 * kV;
      ASSERT_LT(b, 20.0);
      if (g.distance(o + b * dir) <= 0) break;
    }
    for (int it = 0; it < 50; ++it) {
      const double m = 0.5 * (a + b);
      (g.distance(o + m * dir) > 0 ? a : b) = m;
    }
    worstCross = std::max(worstCross, std::abs(kSphere(o + 0.5 * (a + b) * dir)));
    // Inside the ramp (|d| < 1 voxel, so no stencil voxel is clamped) distance() is the SDF.
    const Vec3d p = kSphere.c + (kSphere.r + (2.0 * (n % 97) / 96.0 - 1.0) * kV) * randomUnit(rng);
    worstRamp = std::max(worstRamp, std::abs(g.distance(p) - kSphere(p)));
  }
  std::printf("sphere distance(): zero crossing max error %.4f voxel, ramp max error %.4f voxel\n",
              worstCross / kV, worstRamp / kV);
  EXPECT_LT(worstCross, 0.05 * kV);
  EXPECT_LT(worstRamp, 0.05 * kV);
}

TEST(SdfGrid, SphereInsideMatchesAnalyticAwayFromTheSurface) {
  const SdfGrid g = sphereGrid(kSphere, kV);
  std::mt19937 rng(5);
  const Aabb b = g.spec().bounds().grown(2 * kV);  // also beyond the grid
  std::uniform_real_distribution<double> ux(b.min.x(), b.max.x()), uy(b.min.y(), b.max.y()),
      uz(b.min.z(), b.max.z());
  int checked = 0;
  for (int n = 0; n < 20000; ++n) {
    const Vec3d p(ux(rng), uy(rng), uz(rng));
    const double d = kSphere(p);
    if (std::abs(d) < 0.1 * kV) continue;
    ++checked;
    ASSERT_EQ(g.inside(p), d < 0) << "d = " << d;
  }
  EXPECT_GT(checked, 15000);
}

TEST(SdfGrid, SphereGradientIsTheInwardNormal) {
  const SdfGrid g = sphereGrid(kSphere, kV);
  std::mt19937 rng(3);
  const double w = g.spec().rampHalfWidth();
  for (int n = 0; n < 200; ++n) {
    const Vec3d u = randomUnit(rng);
    const Vec3d gr = g.gradient(kSphere.c + kSphere.r * u);
    EXPECT_GT(-gr.normalized().dot(u), std::cos(degToRad(2.0)));
    EXPECT_NEAR(gr.norm(), 128.0 / w, 0.03 * 128.0 / w);
  }
}

TEST(SdfGrid, BoxRaycastExactOnFacesBoundedAtEdges) {
  const Box box{Vec3d(0.07, -0.04, 0.11), Vec3d(3.13, 2.41, 1.87)};
  const double v = 0.2;
  Aabb bb;
  bb.extend(box.c - box.h);
  bb.extend(box.c + box.h);
  const SdfGrid g = SdfGrid::fromSdf(GridSpec::covering(bb, v, 3 * v), box);
  std::mt19937 rng(13);
  double worstFace = 0, worstEdge = 0;
  int faceHits = 0;
  for (int n = 0; n < 4000; ++n) {
    const Vec3d o = box.c + 8.0 * randomUnit(rng);
    const Vec3d dir = (box.c + box.h.cwiseProduct(randomInBall(rng, 1.0)) - o).normalized();
    const auto t = g.raycast(o, dir, 20.0);
    ASSERT_TRUE(t.has_value());
    const Vec3d p = o + *t * dir;
    const double e = std::abs(box(p));
    if (box.edgeDistance(p) > 2 * v) {
      worstFace = std::max(worstFace, e);
      ++faceHits;
    } else {
      worstEdge = std::max(worstEdge, e);
    }
  }
  std::printf("box raycast: faces max error %.4f voxel (%d hits), edges %.4f voxel\n",
              worstFace / v, faceHits, worstEdge / v);
  EXPECT_GT(faceHits, 2000);
  EXPECT_LT(worstFace, 0.05 * v);
  // On a flat face trilinear interpolation of the linear ramp is exact, so only the byte rounding
  // (half a step = 1/128 voxel) remains: a one-byte bias (1/64 voxel) would show here.
  EXPECT_LT(worstFace, 0.01 * v);
  // A sampled distance field rounds convex edges: at a corner the trilinear 128 level lies about
  // 0.3 voxel inside the sharp corner, whatever the implementation does.
  EXPECT_LT(worstEdge, 0.45 * v);
}

TEST(SdfGrid, MemoryFollowsSurfaceAreaNotVolume) {
  const Sphere s{Vec3d(0.013, 0.021, -0.008), 6.0};
  const SdfGrid coarse = sphereGrid(s, 0.3), fine = sphereGrid(s, 0.15);
  const double ratio = double(fine.memoryBytes()) / double(coarse.memoryBytes());
  std::printf("sphere memory: %zu -> %zu bytes, x%.2f at half the voxel\n", coarse.memoryBytes(),
              fine.memoryBytes(), ratio);
  EXPECT_GT(ratio, 3.3);
  EXPECT_LT(ratio, 4.8);
  const double area = 4 * kPi * s.r * s.r;
  for (const SdfGrid* g : {&coarse, &fine}) {
    const double est = double(SdfGrid::estimateBytes(g->spec(), area));
    std::printf("estimateBytes / memoryBytes = %.3f\n", est / double(g->memoryBytes()));
    EXPECT_NEAR(est / double(g->memoryBytes()), 1.0, 0.15);
  }
}

TEST(SdfGrid, BuildIsDeterministic) {
  const SdfGrid a = sphereGrid(kSphere, kV), b = sphereGrid(kSphere, kV);
  EXPECT_EQ(a.table(), b.table());
  EXPECT_EQ(a.pool(), b.pool());
#ifdef _OPENMP
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const SdfGrid c = sphereGrid(kSphere, kV);
  omp_set_num_threads(threads);
  EXPECT_EQ(a.table(), c.table());
  EXPECT_EQ(a.pool(), c.pool());
#endif
}

TEST(SdfGrid, UniformGridsAllocateNoBricks) {
  GridSpec spec;
  spec.voxel = 0.5;
  spec.dims = Vec3i(40, 33, 17);
  const SdfGrid full(spec, true);
  EXPECT_EQ(full.allocatedBricks(), 0u);
  EXPECT_EQ(full.get(39, 32, 16), 255);
  EXPECT_EQ(full.get(40, 0, 0), 0);
  EXPECT_EQ(full.memoryBytes(), size_t(5 * 5 * 3) * 4);
  const SdfGrid solid = SdfGrid::fromSdf(spec, [](const Vec3d&) { return -100.0; });
  EXPECT_EQ(solid.allocatedBricks(), 0u);
  EXPECT_TRUE(solid.inside(spec.worldOf(Vec3d(20, 16, 8))));
  // A plane just beyond the ramp of the last voxel row: nothing to store either.
  const double zTop = spec.worldOf(Vec3d(0, 0, 16)).z() + spec.rampHalfWidth() + 1e-6;
  const SdfGrid below = SdfGrid::fromSdf(spec, [&](const Vec3d& p) { return p.z() - zTop; });
  EXPECT_EQ(below.allocatedBricks(), 0u);
  EXPECT_EQ(below.get(3, 4, 16), 255);
}

TEST(SdfGrid, GridEdgesAreOutside) {
  GridSpec spec;
  spec.voxel = 0.5;
  spec.origin = Vec3d(1, 2, 3);
  spec.dims = Vec3i(20, 20, 20);
  const SdfGrid g(spec, true);
  EXPECT_EQ(g.get(-1, 5, 5), 0);
  EXPECT_EQ(g.sample(spec.worldOf(Vec3d(-1.0, 5, 5))), 0.0f);
  EXPECT_NEAR(g.sample(spec.worldOf(Vec3d(-0.5, 5, 5))), 127.5f, 1e-4);
  EXPECT_FALSE(g.inside(spec.worldOf(Vec3d(20.2, 5, 5))));
  EXPECT_EQ(g.sample(Vec3d(1e30, 0, 0)), 0.0f);
  EXPECT_EQ(g.sample(Vec3d(std::nan(""), 0, 0)), 0.0f);
  // Entering along +x from outside the grid: the 128 level sits where 255·s = 128 between voxel
  // -1 (0) and voxel 0 (255).
  const Vec3d o = spec.worldOf(Vec3d(-30, 5.3, 7.7));
  const auto t = g.raycast(o, Vec3d::UnitX(), 100.0, 1e-7);
  ASSERT_TRUE(t.has_value());
  EXPECT_NEAR(spec.gridOf(o + *t * Vec3d::UnitX()).x(), -1.0 + 128.0 / 255.0, 1e-5);
  // From inside, leaving through the far face.
  const Vec3d o2 = spec.worldOf(Vec3d(3.2, 5.3, 7.7));
  const auto t2 = g.raycast(o2, Vec3d::UnitX(), 100.0, 1e-7);
  ASSERT_TRUE(t2.has_value());
  EXPECT_NEAR(spec.gridOf(o2 + *t2 * Vec3d::UnitX()).x(), 19.0 + 127.0 / 255.0, 1e-5);
  EXPECT_FALSE(g.raycast(o, -Vec3d::UnitX(), 100.0).has_value());
  EXPECT_FALSE(g.raycast(o, Vec3d::UnitX(), 10.0).has_value());  // tMax short of the grid
}

TEST(SdfGrid, SetGetAndSampleAcrossBrickBoundaries) {
  GridSpec spec;
  spec.voxel = 0.1;
  spec.origin = Vec3d(-0.3, 0.2, 0.05);
  spec.dims = Vec3i(21, 19, 17);  // partial bricks at the far faces
  SdfGrid g(spec, false);
  std::vector<uint8_t> ref(size_t(21 * 19 * 17), 0);
  auto at = [&](int i, int j, int k) -> uint8_t {
    if (i < 0 || j < 0 || k < 0 || i >= 21 || j >= 19 || k >= 17) return 0;
    return ref[size_t(i + 21 * (j + 19 * k))];
  };
  std::mt19937 rng(17);
  std::uniform_int_distribution<int> ui(0, 20), uj(0, 18), uk(0, 16), uv(0, 255);
  for (int n = 0; n < 3000; ++n) {
    const int i = ui(rng), j = uj(rng), k = uk(rng);
    const uint8_t v = uint8_t(uv(rng));
    g.set(i, j, k, v);
    ref[size_t(i + 21 * (j + 19 * k))] = v;
  }
  for (int di = 0; di < 2; ++di)  // the 8 voxels around a brick corner
    for (int dj = 0; dj < 2; ++dj)
      for (int dk = 0; dk < 2; ++dk) {
        g.set(7 + di, 7 + dj, 7 + dk, uint8_t(10 + 30 * (di + 2 * dj + 4 * dk)));
        ref[size_t(7 + di + 21 * (7 + dj + 19 * (7 + dk)))] =
            uint8_t(10 + 30 * (di + 2 * dj + 4 * dk));
      }
  g.set(-1, 0, 0, 200);  // outside: ignored
  g.set(21, 0, 0, 200);
  for (int k = -1; k <= 17; ++k)
    for (int j = -1; j <= 19; ++j)
      for (int i = -1; i <= 21; ++i)
        ASSERT_EQ(g.get(i, j, k), at(i, j, k)) << i << " " << j << " " << k;
  std::uniform_real_distribution<double> ux(-1.5, 21.5), uy(-1.5, 19.5), uz(-1.5, 17.5);
  for (int n = 0; n < 5000; ++n) {
    const Vec3d q = n == 0 ? Vec3d(7.5, 7.5, 7.5) : Vec3d(ux(rng), uy(rng), uz(rng));
    const int i = int(std::floor(q.x())), j = int(std::floor(q.y())), k = int(std::floor(q.z()));
    const double tx = q.x() - i, ty = q.y() - j, tz = q.z() - k;
    double expect = 0;
    for (int c = 0; c < 8; ++c) {
      const int a = c & 1, b = (c >> 1) & 1, e = c >> 2;
      expect += (a ? tx : 1 - tx) * (b ? ty : 1 - ty) * (e ? tz : 1 - tz) * at(i + a, j + b, k + e);
    }
    ASSERT_NEAR(g.sample(spec.worldOf(q)), expect, 2e-3) << q.transpose();
  }
}

TEST(SdfGrid, CompactFreesBricksThatBecameUniform) {
  SdfGrid g = sphereGrid(kSphere, kV);
  const size_t before = g.allocatedBricks();
  ASSERT_GT(before, 10u);
  // Remove the material of the allocated bricks in the lower half (as a cut would): all 0.
  const Vec3i bd = g.brickDims();
  const GridSpec& s = g.spec();
  size_t cleared = 0;
  for (int bk = 0; bk < bd.z() / 2; ++bk)
    for (int bj = 0; bj < bd.y(); ++bj)
      for (int bi = 0; bi < bd.x(); ++bi) {
        if (g.table()[size_t(bi + bd.x() * (bj + bd.y() * bk))] < 2) continue;
        ++cleared;
        for (int k = 0; k < 8; ++k)
          for (int j = 0; j < 8; ++j)
            for (int i = 0; i < 8; ++i) g.set(8 * bi + i, 8 * bj + j, 8 * bk + k, 0);
      }
  ASSERT_GT(cleared, 0u);
  std::vector<uint8_t> snapshot;
  for (int k = 0; k < s.dims.z(); ++k)
    for (int j = 0; j < s.dims.y(); ++j)
      for (int i = 0; i < s.dims.x(); ++i) snapshot.push_back(g.get(i, j, k));
  const size_t bytes = g.memoryBytes();
  EXPECT_EQ(g.compact(), cleared);
  EXPECT_EQ(g.allocatedBricks(), before - cleared);
  EXPECT_EQ(g.memoryBytes(), bytes - cleared * 512);
  size_t idx = 0;
  for (int k = 0; k < s.dims.z(); ++k)
    for (int j = 0; j < s.dims.y(); ++j)
      for (int i = 0; i < s.dims.x(); ++i) ASSERT_EQ(g.get(i, j, k), snapshot[idx++]);
  EXPECT_EQ(g.compact(), 0u);
  // Setting a uniform brick's own value allocates nothing.
  g.set(0, 0, 0, 0);
  EXPECT_EQ(g.allocatedBricks(), before - cleared);
}

// A device copy (here a stand-in without device memory: only the host side is tested) must
// describe the host layout, is shared by copies of the grid and is dropped by whatever may change
// the bytes: set() and compact().
TEST(SdfGrid, DeviceCopyFollowsTheHostBytes) {
  SdfGrid g = sphereGrid(kSphere, kV);
  auto copy = std::make_shared<SdfGridDeviceCopy>();
  copy->tableEntries = g.table().size();
  copy->poolBytes = g.pool().size() + 1;
  EXPECT_THROW(g.attachDeviceCopy(copy), InternalError);
  EXPECT_FALSE(g.deviceCopy());
  copy->poolBytes = g.pool().size();
  g.attachDeviceCopy(copy);
  EXPECT_EQ(g.deviceCopy().get(), copy.get());
  SdfGrid h = g;
  EXPECT_EQ(h.deviceCopy().get(), copy.get());
  h.set(1, 1, 1, 200);
  EXPECT_FALSE(h.deviceCopy());
  EXPECT_TRUE(g.deviceCopy());
  g.compact();
  EXPECT_FALSE(g.deviceCopy());
  EXPECT_EQ(copy.use_count(), 1);  // nobody else holds the bytes
}

// A device-only grid (the CUDA voxelizer's with hostCopy = false; here a stand-in whose device
// pointers are never read) keeps the layout and the device view, and refuses every host read or
// edit instead of reading bytes it does not have.
TEST(SdfGrid, DeviceOnlyGridRefusesHostReads) {
  const SdfGrid ref = sphereGrid(kSphere, kV);
  auto copy = std::make_shared<SdfGridDeviceCopy>();
  copy->tableEntries = ref.table().size() + 1;
  copy->poolBytes = ref.pool().size();
  EXPECT_THROW(SdfGrid::onDeviceOnly(ref.spec(), copy), InternalError);
  EXPECT_THROW(SdfGrid::onDeviceOnly(ref.spec(), nullptr), InternalError);
  copy->tableEntries = ref.table().size();
  static const uint32_t kTable = 0;
  static const uint8_t kPool = 0;
  copy->table = &kTable;
  copy->pool = &kPool;
  SdfGrid g = SdfGrid::onDeviceOnly(ref.spec(), copy);
  EXPECT_FALSE(g.hasHostBytes());
  EXPECT_TRUE(ref.hasHostBytes());
  EXPECT_EQ(g.allocatedBricks(), ref.allocatedBricks());
  EXPECT_GT(g.allocatedBricks(), 0u);
  EXPECT_EQ(g.memoryBytes(), 0u);
  EXPECT_EQ(g.brickDims(), ref.brickDims());
  const SdfGridView d = g.deviceView();
  EXPECT_EQ(d.table, &kTable);
  EXPECT_EQ(d.pool, &kPool);
  EXPECT_EQ(d.nx, ref.view().nx);
  EXPECT_THROW(ref.deviceView(), InternalError);  // no device copy
  const SdfGrid h = g;                            // copies are device-only too
  EXPECT_FALSE(h.hasHostBytes());
  EXPECT_THROW(h.view(), InternalError);
  EXPECT_THROW(g.get(1, 1, 1), InternalError);
  EXPECT_THROW(g.sample(Vec3d::Zero()), InternalError);
  EXPECT_THROW(g.distance(Vec3d::Zero()), InternalError);
  EXPECT_THROW(g.gradient(Vec3d::Zero()), InternalError);
  EXPECT_THROW(g.raycast(Vec3d(0, 0, 10), Vec3d(0, 0, -1), 20), InternalError);
  EXPECT_THROW(g.table(), InternalError);
  EXPECT_THROW(g.pool(), InternalError);
  EXPECT_THROW(g.set(1, 1, 1, 255), InternalError);
  EXPECT_THROW(g.compact(), InternalError);
  EXPECT_EQ(g.deviceCopy().get(), copy.get());  // the refused edits dropped nothing
}

TEST(SdfGrid, InvalidSpecsAreInputErrors) {
  GridSpec s;
  s.dims = Vec3i(10, 10, 10);
  s.voxel = 0;
  EXPECT_THROW(SdfGrid g(s), InputError);
  s.voxel = std::nan("");
  EXPECT_THROW(SdfGrid g(s), InputError);
  s.voxel = 1;
  s.dims = Vec3i(10, 0, 10);
  EXPECT_THROW(SdfGrid g(s), InputError);
  s.dims = Vec3i(1 << 20, 1 << 20, 1 << 20);  // 2^51 bricks: the table cannot index them
  EXPECT_THROW(SdfGrid::fromSdf(s, [](const Vec3d&) { return 1.0; }), InputError);
  s.dims = Vec3i(10, 10, 10);
  s.rampVoxels = 0;
  EXPECT_THROW(SdfGrid g(s), InputError);
}

class SdfGridBudget : public ::testing::Test {
 protected:
  void TearDown() override { setMemoryBudget(0); }
};

TEST_F(SdfGridBudget, HugeTableIsRefusedWithItsSize) {
  setMemoryBudget(1 << 20);
  GridSpec s;
  s.voxel = 0.01;
  s.dims = Vec3i(1024, 1024, 1024);  // 128³ bricks: an 8 MiB table
  try {
    SdfGrid g(s);
    FAIL() << "no refusal";
  } catch (const ResourceError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("needs 8.00 MiB"), std::string::npos) << m;
    EXPECT_NE(m.find("memory budget 1.00 MiB (--max-memory)"), std::string::npos) << m;
    EXPECT_NE(m.find("largest voxel"), std::string::npos) << m;
  }
}

TEST_F(SdfGridBudget, FromSdfRefusesAPoolOverBudgetWithItsSize) {
  setMemoryBudget(4 << 20);
  const Sphere s{Vec3d::Zero(), 10.0};
  Aabb box;
  box.extend(Vec3d::Constant(-10));
  box.extend(Vec3d::Constant(10));
  const GridSpec spec = GridSpec::covering(box, 0.05, 0.2);
  const double est = double(SdfGrid::estimateBytes(spec, 4 * kPi * 100));
  try {
    SdfGrid::fromSdf(spec, s);
    FAIL() << "no refusal";
  } catch (const ResourceError& e) {
    const std::string m = e.what();
    const size_t at = m.find("needs ");
    ASSERT_NE(at, std::string::npos) << m;
    const double mib = std::stod(m.substr(at + 6));
    ASSERT_NE(m.find(" MiB, more than the memory budget 4.00 MiB"), std::string::npos) << m;
    EXPECT_NEAR(mib * 1024 * 1024 / est, 1.0, 0.15) << m;
  }
}

}  // namespace
}  // namespace voxcam
