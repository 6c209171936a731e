// CUDA equals CPU for the planner's kernels on random parts: voxelize (both methods), the
// height-map ray cast, the gouge-free update, blank stamping and the exact mesh drop (batched
// drops and liftOnMesh, ball, flat and profile cutters). Skips without a device.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <string>

#include "core/errors.h"
#include "core/parallel.h"
#include "core/voxelize.h"
#include "core/voxelize_setup.h"
#include "planner/gouge_free.h"
#include "planner/machining_plane.h"
#include "planner/mesh_drop.h"
#include "planner/mesh_drop_cases.h"
#include "planner/plan_job.h"
#include "planner/raycast_device.h"
#include "planner/test_parts.h"

using namespace voxcam;
using namespace voxcam::planner;

namespace {

#define REQUIRE_DEVICE() \
  if (!cudaAvailable()) GTEST_SKIP() << "no CUDA device"

// A random bumpy height-field part (seeded): sums of Gaussian bumps on a block.
Mesh randomPart(uint32_t seed, int res = 80) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  struct Bump {
    double x, y, h, s;
  };
  std::vector<Bump> bumps;
  for (int k = 0; k < 8; ++k)
    bumps.push_back({12 * u(rng), 10 * u(rng), 3 * u(rng) - 1, 0.8 + 2 * u(rng)});
  auto f = [bumps](double x, double y) {
    double z = 4;
    for (const auto& b : bumps)
      z += b.h * std::exp(-((x - b.x) * (x - b.x) + (y - b.y) * (y - b.y)) / (b.s * b.s));
    return z;
  };
  return heightFieldMesh(f, 0, 12, 0, 10, res, res, 0.0);
}

}  // namespace

TEST(PlannerGpu, VoxelizeMatchesCpu) {
  REQUIRE_DEVICE();
  for (uint32_t seed : {1u, 2u, 3u}) {
    const Mesh m = randomPart(seed);
    for (VoxelizeMethod method : {VoxelizeMethod::NarrowBand, VoxelizeMethod::Supersample}) {
      VoxelizeOptions o;
      o.voxel = 0.2;
      o.method = method;
      o.supersample = 4;
      const double margin = 0.5 * o.rampVoxels * o.voxel + 2 * o.voxel;
      const GridSpec spec = GridSpec::covering(m.bounds(), o.voxel, margin, o.rampVoxels);
      const VoxelBricks a = voxelizeBricksCpu(m, spec, o), b = voxelizeBricksCuda(m, spec, o);
      ASSERT_EQ(a.table, b.table);
      ASSERT_EQ(a.pool.size(), b.pool.size());
      int maxDiff = 0;
      for (size_t k = 0; k < a.pool.size(); ++k)
        maxDiff = std::max(maxDiff, std::abs(int(a.pool[k]) - int(b.pool[k])));
      EXPECT_LE(maxDiff, 1) << "seed " << seed;  // rounding of sqrt/encode at a .5 tie at most
    }
  }
}

TEST(PlannerGpu, RaycastMatchesCpu) {
  REQUIRE_DEVICE();
  const Mesh m = randomPart(7);
  VoxelizeOptions o;
  o.voxel = 0.15;
  const SdfGrid g = voxelize(m, o);
  const MachiningPlane plane = MachiningPlane::above(m.bounds(), 1.0, 2.0);
  const HeightMap layout = rayGrid(plane, 0.07);
  const HeightMap a = castHeightMap(g, plane, layout), b = castHeightMapCuda(g, plane, layout);
  ASSERT_EQ(a.z.size(), b.z.size());
  for (size_t k = 0; k < a.z.size(); ++k) {
    if (std::isnan(a.z[k])) {
      EXPECT_TRUE(std::isnan(b.z[k]));
      continue;
    }
    ASSERT_NEAR(a.z[k], b.z[k], 1e-5) << k;
  }
}

TEST(PlannerGpu, ResidentGridCastsMatchCpu) {
  REQUIRE_DEVICE();
  const Mesh m = randomPart(9);
  VoxelizeOptions o;
  o.voxel = 0.15;
  const SdfGrid g = voxelize(m, o);
  const MachiningPlane plane = MachiningPlane::above(m.bounds(), 1.0, 2.0);
  const DeviceSdfGrid d(g);
  for (double spacing : {0.07, 0.15}) {  // two casts on one upload
    const HeightMap layout = rayGrid(plane, spacing);
    RaycastOptions ro;
    ro.maxDepth = spacing < 0.1 ? -1 : 4.0;
    const HeightMap a = castHeightMap(g, plane, layout, ro), b = d.cast(plane, layout, ro);
    ASSERT_EQ(a.z.size(), b.z.size());
    for (size_t k = 0; k < a.z.size(); ++k) {
      if (std::isnan(a.z[k])) {
        EXPECT_TRUE(std::isnan(b.z[k])) << k;
        continue;
      }
      ASSERT_NEAR(a.z[k], b.z[k], 1e-5) << k;
    }
  }
}

// The CUDA voxelizer leaves its grid's bytes on the device (SdfGrid::deviceCopy): a cast from
// them gives the same heights, bit for bit, as a cast that uploads the host's bytes, and a
// mutation of a copy of the grid drops only that copy's device bytes.
TEST(PlannerGpu, VoxelizedGridCastsFromItsDeviceCopy) {
  REQUIRE_DEVICE();
  const Mesh m = randomPart(11);
  VoxelizeOptions o;
  o.voxel = 0.15;
  o.backend = Backend::Cuda;
  const SdfGrid g = voxelize(m, o);
  ASSERT_TRUE(g.deviceCopy());
  EXPECT_EQ(g.deviceCopy()->tableEntries, g.table().size());
  EXPECT_EQ(g.deviceCopy()->poolBytes, g.pool().size());
  SdfGrid uploaded = g;
  uploaded.attachDeviceCopy(nullptr);
  const MachiningPlane plane = MachiningPlane::above(m.bounds(), 1.0, 2.0);
  const HeightMap layout = rayGrid(plane, 0.07);
  const HeightMap a = castHeightMapCuda(g, plane, layout),
                  b = castHeightMapCuda(uploaded, plane, layout),
                  c = castHeightMap(g, plane, layout);
  ASSERT_EQ(a.z.size(), b.z.size());
  size_t hits = 0;
  for (size_t k = 0; k < a.z.size(); ++k) {
    ASSERT_EQ(std::memcmp(&a.z[k], &b.z[k], sizeof(float)), 0) << k;
    if (std::isnan(c.z[k])) {
      EXPECT_TRUE(std::isnan(a.z[k])) << k;
      continue;
    }
    ASSERT_NEAR(a.z[k], c.z[k], 1e-5) << k;
    ++hits;
  }
  EXPECT_GT(hits, a.z.size() / 2);
  SdfGrid edited = g;
  edited.set(10, 10, 10, 255);
  EXPECT_FALSE(edited.deviceCopy());
  EXPECT_TRUE(g.deviceCopy());
}

// hostCopy = false (the planner's): the same device bytes, nothing on the host, and a cast of it
// gives the heights of the grid with its host copy bit for bit.
TEST(PlannerGpu, DeviceOnlyVoxelizationCastsTheSameHeights) {
  REQUIRE_DEVICE();
  const Mesh m = randomPart(12);
  VoxelizeOptions o;
  o.voxel = 0.15;
  o.backend = Backend::Cuda;
  const SdfGrid g = voxelize(m, o);
  o.hostCopy = false;
  const SdfGrid d = voxelize(m, o);
  ASSERT_FALSE(d.hasHostBytes());
  ASSERT_TRUE(d.deviceCopy());
  EXPECT_EQ(d.deviceCopy()->tableEntries, g.table().size());
  EXPECT_EQ(d.deviceCopy()->poolBytes, g.pool().size());
  EXPECT_EQ(d.allocatedBricks(), g.allocatedBricks());
  EXPECT_THROW(d.view(), InternalError);
  const MachiningPlane plane = MachiningPlane::above(m.bounds(), 1.0, 2.0);
  const HeightMap layout = rayGrid(plane, 0.07);
  RaycastOptions ro;
  ro.backend = Backend::Cuda;
  const HeightMap a = castHeightMapCuda(g, plane, layout), b = castHeightMap(d, plane, layout, ro);
  ASSERT_EQ(a.z.size(), b.z.size());
  size_t hits = 0;
  for (size_t k = 0; k < a.z.size(); ++k) {
    ASSERT_EQ(std::memcmp(&a.z[k], &b.z[k], sizeof(float)), 0) << k;
    hits += !std::isnan(a.z[k]);
  }
  EXPECT_GT(hits, a.z.size() / 2);
  // On the CPU the option is ignored: the grid has its bytes.
  o.backend = Backend::Cpu;
  EXPECT_TRUE(voxelize(m, o).hasHostBytes());
}

// The voxelizer on both backends into whole SdfGrids (uniform bricks folded into tags).
TEST(PlannerGpu, VoxelizeGridsMatchCpu) {
  REQUIRE_DEVICE();
  const Mesh m = randomPart(5, 120);
  VoxelizeOptions o;
  o.voxel = 0.1;
  const SdfGrid a = voxelize(m, o);
  o.backend = Backend::Cuda;
  const SdfGrid b = voxelize(m, o);
  ASSERT_EQ(a.table(), b.table());
  ASSERT_EQ(a.pool().size(), b.pool().size());
  int maxDiff = 0;
  for (size_t k = 0; k < a.pool().size(); ++k)
    maxDiff = std::max(maxDiff, std::abs(int(a.pool()[k]) - int(b.pool()[k])));
  EXPECT_LE(maxDiff, 1);
}

TEST(PlannerGpu, DropAndStampMatchCpu) {
  REQUIRE_DEVICE();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  HeightMap part(Vec2d(0, 0), 0.1, 150, 120), blank(Vec2d(0, 0), 0.1, 150, 120);
  for (auto& z : part.z) z = float(5 + 2 * u(rng));
  for (size_t k = 0; k < part.z.size(); k += 17)
    part.z[k] = std::numeric_limits<float>::quiet_NaN();
  for (auto& z : blank.z) z = float(9 + u(rng));
  for (const char* tool : {"ball:6", "bull:4:1", "vee:5:60"}) {
    const Cutter c = Cutter::parse(tool);
    const DropKernel k = makeDropKernel(c, 0.1, 4);
    const DropMap pm(part, k), bm(blank, k);
    std::vector<Vec3d> pts;
    for (int n = 0; n < 4000; ++n) pts.emplace_back(-1 + 17 * u(rng), -1 + 14 * u(rng), 0);
    DropRequest req;
    req.part = &pm;
    req.blank = &bm;
    req.depthOfCut = 2.5;
    req.floorZ = 0;
    std::vector<Vec3d> a = pts, b = pts;
    dropPoints(req, a, Backend::Cpu);
    dropPointsCuda(req, b);
    for (size_t n = 0; n < a.size(); ++n) ASSERT_EQ(a[n], b[n]) << tool << " " << n;
    DropMap sa(blank, k), sb(blank, k);
    stampPoints(sa, a, Backend::Cpu);
    stampPointsCuda(sb, a);
    EXPECT_EQ(sa.padded(), sb.padded()) << tool;
  }
}

namespace {

// n thin slabs stacked in z, 0.5 mm thick with 0.5 mm gaps: every column through them crosses the
// surface 2n times (the old narrow-band kernel stored at most 32 crossings per column).
Mesh stackedSlabs(int n) {
  Mesh m;
  for (int s = 0; s < n; ++s) {
    const Mesh b = boxMesh(Aabb{Vec3d(0.3, 0.2, 1.0 * s), Vec3d(3.1, 2.6, 1.0 * s + 0.5)});
    const int base = int(m.vertices.size());
    m.vertices.insert(m.vertices.end(), b.vertices.begin(), b.vertices.end());
    for (const auto& t : b.triangles) m.triangles.emplace_back(t + Eigen::Vector3i::Constant(base));
  }
  return m;
}

void expectSameBricks(const VoxelBricks& a, const VoxelBricks& b, const char* what) {
  ASSERT_EQ(a.table, b.table) << what;
  ASSERT_EQ(a.pool.size(), b.pool.size()) << what;
  int maxDiff = 0;
  for (size_t k = 0; k < a.pool.size(); ++k)
    maxDiff = std::max(maxDiff, std::abs(int(a.pool[k]) - int(b.pool[k])));
  EXPECT_LE(maxDiff, 1) << what;
}

}  // namespace

// The narrow band counts crossings without storing them: 120 crossings per column are fine, and
// inside/outside alternates slab by slab as on the CPU. 60 mm tall: more than 64 brick layers, so
// the tag kernel's layer groups are crossed too.
TEST(PlannerGpu, VoxelizeManyCrossingsMatchesCpu) {
  REQUIRE_DEVICE();
  constexpr int kSlabs = 60;
  const Mesh m = stackedSlabs(kSlabs);
  VoxelizeOptions o;
  o.voxel = 0.1;
  const double margin = 0.5 * o.rampVoxels * o.voxel + 2 * o.voxel;
  const GridSpec spec = GridSpec::covering(m.bounds(), o.voxel, margin, o.rampVoxels);
  const VoxelBricks a = voxelizeBricksCpu(m, spec, o), b = voxelizeBricksCuda(m, spec, o);
  expectSameBricks(a, b, "60 slabs");
  // Analytic check of the device grid: a voxel centre mid-slab is inside, mid-gap is outside.
  const SdfGrid g = sdfGridFromBricks(spec, b);
  for (int s = 0; s < kSlabs; ++s) {
    EXPECT_GT(g.sample(Vec3d(1.7, 1.4, 1.0 * s + 0.25)), 200.0f) << "slab " << s;
    if (s + 1 < kSlabs) {
      EXPECT_LT(g.sample(Vec3d(1.7, 1.4, 1.0 * s + 0.75)), 55.0f) << "gap " << s;
    }
  }
}

// Meshes smaller than a brick column and parts off the grid origin: odd sizes through every
// kernel's bounds.
TEST(PlannerGpu, VoxelizeOddSizesMatchCpu) {
  REQUIRE_DEVICE();
  for (int res : {3, 17, 41}) {
    const Mesh m = randomPart(100 + uint32_t(res), res);
    for (double voxel : {0.13, 0.31}) {
      VoxelizeOptions o;
      o.voxel = voxel;
      const double margin = 0.5 * o.rampVoxels * o.voxel + 2 * o.voxel;
      const GridSpec spec = GridSpec::covering(m.bounds(), o.voxel, margin, o.rampVoxels);
      expectSameBricks(voxelizeBricksCpu(m, spec, o), voxelizeBricksCuda(m, spec, o), "odd size");
    }
  }
}

// The update reuses one device workspace: calls of growing and shrinking sizes, with and without
// a blank, and points far off the map (their 32-bit lattice indices are clamped) equal the CPU.
TEST(PlannerGpu, DropWorkspaceReuseAndFarPointsMatchCpu) {
  REQUIRE_DEVICE();
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> u(0, 1);
  HeightMap part(Vec2d(-3, 2), 0.1, 97, 61), blank(Vec2d(-3, 2), 0.1, 97, 61);
  for (auto& z : part.z) z = float(1 + 3 * u(rng));
  for (auto& z : blank.z) z = float(6 + u(rng));
  const DropKernel k = makeDropKernel(Cutter::parse("ball:3"), 0.1, 4);
  const DropMap pm(part, k), bm(blank, k);
  for (int n : {1, 5000, 300, 20000, 0, 7}) {
    std::vector<Vec3d> pts;
    for (int q = 0; q < n; ++q) pts.emplace_back(-5 + 14 * u(rng), 0 + 10 * u(rng), 0);
    if (n > 2) {
      pts[0] = Vec3d(1e9, -1e9, 0);  // lattice index beyond 32 bits: no material
      pts[1] = Vec3d(-4e7, 5, 0);
    }
    for (bool withBlank : {false, true}) {
      DropRequest req;
      req.part = &pm;
      if (withBlank) {
        req.blank = &bm;
        req.depthOfCut = 1.5;
      }
      req.floorZ = -2;
      std::vector<Vec3d> a = pts, b = pts;
      dropPoints(req, a, Backend::Cpu);
      dropPointsCuda(req, b);
      ASSERT_EQ(a.size(), b.size());
      for (size_t q = 0; q < a.size(); ++q) ASSERT_EQ(a[q], b[q]) << n << " " << q;
    }
  }
}

// The device setup (default) and the host-prepared path (VoxelizeOptions::cudaHostSetup) give
// the CPU's bricks, both methods; a bad triangle index is an InputError on the device path.
TEST(PlannerGpu, VoxelizeHostAndDeviceSetupMatchCpu) {
  REQUIRE_DEVICE();
  const Mesh m = randomPart(13, 60);
  for (VoxelizeMethod method : {VoxelizeMethod::NarrowBand, VoxelizeMethod::Supersample}) {
    VoxelizeOptions o;
    o.voxel = 0.17;
    o.method = method;
    o.supersample = 3;
    const double margin = 0.5 * o.rampVoxels * o.voxel + 2 * o.voxel;
    const GridSpec spec = GridSpec::covering(m.bounds(), o.voxel, margin, o.rampVoxels);
    const VoxelBricks a = voxelizeBricksCpu(m, spec, o);
    // voxelizeBricksCuda's default path (vox::voxelizeBricksDeviceMesh); through the public
    // entry so that a build without CUDA still links (the test skips there).
    const VoxelBricks dev = voxelizeBricksCuda(m, spec, o);
    expectSameBricks(a, dev, "device setup");
    o.cudaHostSetup = true;
    const VoxelBricks host = voxelizeBricksCuda(m, spec, o);
    expectSameBricks(a, host, "host setup");
  }
  Mesh bad = m;
  bad.triangles[5][1] = int(bad.vertices.size()) + 3;
  VoxelizeOptions o;
  o.voxel = 0.2;
  const GridSpec spec = GridSpec::covering(bad.bounds(), o.voxel, 0.6, o.rampVoxels);
  EXPECT_THROW(voxelizeBricksCuda(bad, spec, o), InputError);
}

// voxelize() on CUDA runs the closed-mesh check and adoptBricks' compaction on the device
// (vox::voxelizeGridDevice): the grid equals the host's adoption of the device's raw bricks, byte
// for byte, both methods, odd sizes included; an open mesh is refused with the CPU's message, and
// checkClosed = false lets it through as on the CPU.
TEST(PlannerGpu, VoxelizeCompactedOnDeviceMatchesHostAdoption) {
  REQUIRE_DEVICE();
  for (int res : {5, 60}) {
    const Mesh m = randomPart(40 + uint32_t(res), res);
    for (VoxelizeMethod method : {VoxelizeMethod::NarrowBand, VoxelizeMethod::Supersample}) {
      VoxelizeOptions o;
      o.voxel = res == 5 ? 0.29 : 0.13;
      o.method = method;
      o.supersample = 3;
      o.backend = Backend::Cuda;
      const double margin = 0.5 * o.rampVoxels * o.voxel + 2 * o.voxel;
      const GridSpec spec = GridSpec::covering(m.bounds(), o.voxel, margin, o.rampVoxels);
      const SdfGrid dev = voxelize(m, spec, o);
      const SdfGrid host = sdfGridFromBricks(spec, voxelizeBricksCuda(m, spec, o));
      ASSERT_EQ(dev.table(), host.table()) << res;
      ASSERT_EQ(dev.pool(), host.pool()) << res;
      EXPECT_GT(dev.allocatedBricks(), 0u);
    }
  }
  // An octahedron of 8 large facets: most bricks of its facets' band boxes lie far from them and
  // come out uniform, inside and outside, so the compaction has work to do.
  {
    Mesh oct;
    const double r = 3.1;
    oct.vertices = {Vec3d(r, 0.2, 0.1),  Vec3d(-r, 0.2, 0.1), Vec3d(0.1, r, 0.2),
                    Vec3d(0.1, -r, 0.2), Vec3d(0.2, 0.1, r),  Vec3d(0.2, 0.1, -r)};
    oct.triangles = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                     {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
    VoxelizeOptions o;
    o.voxel = 0.07;
    o.backend = Backend::Cuda;
    const double margin = 0.5 * o.rampVoxels * o.voxel + 2 * o.voxel;
    const GridSpec spec = GridSpec::covering(oct.bounds(), o.voxel, margin, o.rampVoxels);
    const SdfGrid dev = voxelize(oct, spec, o);
    const VoxelBricks raw = voxelizeBricksCuda(oct, spec, o);
    const SdfGrid host = sdfGridFromBricks(spec, raw);
    ASSERT_EQ(dev.table(), host.table());
    ASSERT_EQ(dev.pool(), host.pool());
    EXPECT_LT(dev.allocatedBricks() * 512, raw.pool.size() / 2);  // most were uniform
    EXPECT_GT(dev.sample(Vec3d(0.1, 0.1, 0.1)), 250.0f);          // the centre is inside
  }
  Mesh open = randomPart(3, 20);
  open.triangles.pop_back();
  VoxelizeOptions o;
  o.voxel = 0.3;
  std::string cpuMsg, gpuMsg;
  try {
    o.backend = Backend::Cpu;
    voxelize(open, o);
  } catch (const InputError& e) {
    cpuMsg = e.what();
  }
  try {
    o.backend = Backend::Cuda;
    voxelize(open, o);
  } catch (const InputError& e) {
    gpuMsg = e.what();
  }
  EXPECT_FALSE(cpuMsg.empty());
  EXPECT_EQ(gpuMsg, cpuMsg);
  o.checkClosed = false;
  EXPECT_NO_THROW(voxelize(open, o));
}

namespace {

// Bit-for-bit equal drops (mesh_drop_math.h: the same code, no FMA contraction on either side);
// on a mismatch, how many and by how much.
void expectSameDrops(const std::vector<double>& a, const std::vector<double>& b,
                     const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  size_t bad = 0, first = a.size();
  double worst = 0;
  for (size_t k = 0; k < a.size(); ++k)
    if (std::memcmp(&a[k], &b[k], sizeof(double)) != 0) {
      if (!bad++) first = k;
      worst = std::max(worst, std::abs(a[k] - b[k]));
    }
  EXPECT_EQ(bad, 0u) << what << ": " << bad << " of " << a.size() << " differ, worst by " << worst
                     << " mm, first at " << first;
}

}  // namespace

// A 200k-triangle freeform part (a ridge between vertices, bumps): 50k random points with and
// without lower bounds, ball and flat ends, on the GPU equal the CPU's drops.
TEST(PlannerGpu, MeshDropManyMatchesCpu) {
  REQUIRE_DEVICE();
  const Mesh part = testcases::freeformPart(317);
  ASSERT_GT(part.size(), 200000u);
  const testcases::DropQueries q = testcases::randomQueries(50000, 5);
  const size_t n = q.atLeast.size();
  for (const char* tool : {"ball:3", "flat:4", "ball:1"}) {
    const MeshDrop d(part, Cutter::parse(tool));
    for (bool bounded : {false, true}) {
      const double* lo = bounded ? q.atLeast.data() : nullptr;
      std::vector<double> a(n), b(n);
      d.dropMany(q.xy.data(), lo, n, a.data(), Backend::Cpu);
      d.dropMany(q.xy.data(), lo, n, b.data(), Backend::Cuda);
      expectSameDrops(a, b, std::string(tool) + (bounded ? " bounded" : " unbounded"));
    }
  }
}

// belowMany on the GPU (dropMany's kernel bounded just below the level) gives the CPU's answers
// (its search stopped at the level): levels on the drops, an ulp either side, and off them.
TEST(PlannerGpu, MeshDropBelowManyMatchesCpu) {
  REQUIRE_DEVICE();
  const Mesh part = testcases::freeformPart(120);
  const testcases::DropQueries q = testcases::randomQueries(20000, 11);
  const size_t n = q.atLeast.size();
  for (const char* tool : {"ball:3", "flat:4"}) {
    const MeshDrop d(part, Cutter::parse(tool));
    std::vector<double> z(n);
    d.dropMany(q.xy.data(), nullptr, n, z.data(), Backend::Cpu);
    std::vector<double> xy, level;
    for (size_t k = 0; k < n; ++k) {
      if (!std::isfinite(z[k])) continue;
      for (double lv : {z[k], std::nextafter(z[k], 1e300), z[k] - 0.5, z[k] + 0.5}) {
        xy.push_back(q.xy[2 * k]), xy.push_back(q.xy[2 * k + 1]);
        level.push_back(lv);
      }
    }
    std::vector<uint8_t> a(level.size()), b(level.size());
    d.belowMany(xy.data(), level.data(), level.size(), a.data(), Backend::Cpu);
    d.belowMany(xy.data(), level.data(), level.size(), b.data(), Backend::Cuda);
    size_t bad = 0;
    for (size_t k = 0; k < a.size(); ++k) bad += a[k] != b[k];
    EXPECT_EQ(bad, 0u) << tool << ": of " << a.size();
  }
}

// A steep-and-shallow plan on the device (the contours' field and bisection through dropMany /
// belowMany on the GPU, issue 24) is the CPU's plan point for point: a dome's flanks get contours.
TEST(PlannerGpu, SteepAndShallowPlanMatchesCpu) {
  REQUIRE_DEVICE();
  const Mesh part = heightFieldMesh(
      [](double x, double y) {
        const double r2 = (x - 10) * (x - 10) + (y - 10) * (y - 10);
        return 2 + (r2 < 49 ? std::sqrt(49 - r2) : 0.0);
      },
      0, 20, 0, 20, 160, 160, 0.0);
  PlanOptions o;
  o.voxel = 0.25;
  o.raySpacing = 0.125;
  o.sub = 2;
  o.finishTool = "ball:2";
  o.stepover = 0.5;
  o.strategy = FinishStrategy::SteepAndShallow;
  o.blank = "box:0,0,0,20,20,10";
  o.backend = Backend::Cpu;
  const PlanResult a = planMesh(part, o);
  o.backend = Backend::Cuda;
  const PlanResult b = planMesh(part, o);
  EXPECT_GT(a.stats.contourPasses, 5u);
  EXPECT_EQ(a.stats.contourPoints, b.stats.contourPoints);
  ASSERT_EQ(a.toolpath.operations.size(), b.toolpath.operations.size());
  for (size_t k = 0; k < a.toolpath.operations.size(); ++k) {
    const auto& pa = a.toolpath.operations[k].points;
    const auto& pb = b.toolpath.operations[k].points;
    ASSERT_EQ(pa.size(), pb.size()) << k;
    size_t bad = 0;
    for (size_t i = 0; i < pa.size(); ++i) bad += pa[i].p != pb[i].p || pa[i].kind != pb[i].kind;
    EXPECT_EQ(bad, 0u) << "operation " << k << " of " << pa.size() << " points";
  }
}

// One MeshDrop's device tables and buffers serve calls of growing and shrinking sizes (and Auto,
// which stays on the GPU once the tables are there); far points find no triangle on both.
TEST(PlannerGpu, MeshDropManyBatchSizesMatchCpu) {
  REQUIRE_DEVICE();
  const Mesh part = testcases::freeformPart(80);
  const MeshDrop d(part, Cutter::parse("ball:2"));
  for (size_t n : {size_t(1), size_t(5000), size_t(0), size_t(300), size_t(20000), size_t(7)}) {
    testcases::DropQueries q = testcases::randomQueries(n, uint32_t(n) + 3);
    if (n > 2) {
      q.xy[0] = 1e300, q.xy[1] = -1e300;  // beyond int's range: no bucket
      q.xy[2] = -4e9;
    }
    for (Backend gpu : {Backend::Cuda, Backend::Auto}) {
      std::vector<double> a(n), b(n);
      d.dropMany(q.xy.data(), q.atLeast.data(), n, a.data(), Backend::Cpu);
      d.dropMany(q.xy.data(), q.atLeast.data(), n, b.data(), gpu);
      expectSameDrops(a, b, "n = " + std::to_string(n));
    }
  }
}

// liftOnMesh's batches on the GPU give the CPU's passes: the same points lifted, the same
// midpoints inserted in the same order.
TEST(PlannerGpu, MeshDropLiftMatchesCpu) {
  REQUIRE_DEVICE();
  const Mesh part = testcases::freeformPart(120);
  for (const char* tool : {"ball:3", "flat:2"}) {
    const MeshDrop d(part, Cutter::parse(tool));
    const testcases::LiftCase c = testcases::liftCase(d, 0.1);
    std::vector<std::vector<Vec3d>> a = c.passes, b = c.passes;
    const MeshLiftStats sa = liftOnMesh(d, c.layout, c.sharp, a, 0.001, Backend::Cpu);
    const MeshLiftStats sb = liftOnMesh(d, c.layout, c.sharp, b, 0.001, Backend::Cuda);
    EXPECT_GT(sa.lifted, 10u) << tool;
    EXPECT_GT(sa.inserted, 10u) << tool;
    EXPECT_EQ(sa.checked, sb.checked) << tool;
    EXPECT_EQ(sa.lifted, sb.lifted) << tool;
    EXPECT_EQ(sa.inserted, sb.inserted) << tool;
    EXPECT_EQ(sa.maxLift, sb.maxLift) << tool;
    ASSERT_EQ(a.size(), b.size());
    for (size_t p = 0; p < a.size(); ++p) {
      ASSERT_EQ(a[p].size(), b[p].size()) << tool << " pass " << p;
      for (size_t k = 0; k < a[p].size(); ++k) ASSERT_EQ(a[p][k], b[p][k]) << tool << " " << p;
    }
  }
}

// Cutters with a convex profile (mesh_drop.h): bull noses, a vee, a taper and the generalized
// cutter with all three pieces of eq. 4.7. The kernel's drops (its Profile instance: the torus
// edge's Newton steps, the cones' closed forms) equal the CPU's bit for bit, with and without
// lower bounds, and liftOnMesh on the GPU gives the CPU's passes.
TEST(PlannerGpu, MeshDropProfileCuttersMatchCpu) {
  REQUIRE_DEVICE();
  const Mesh part = testcases::freeformPart(200);
  const testcases::DropQueries q = testcases::randomQueries(30000, 13);
  const size_t n = q.atLeast.size();
  const char* const generalized = R"({"R1": 1, "R2": 1, "beta1_deg": 10, "beta2_deg": 20, "L": 3})";
  for (const char* tool : {"bull:6:1", "bull:2:0.5", "vee:4:90", "taper:4:1:20", generalized}) {
    const MeshDrop d(part, Cutter::parse(tool));
    for (bool bounded : {false, true}) {
      const double* lo = bounded ? q.atLeast.data() : nullptr;
      std::vector<double> a(n), b(n);
      d.dropMany(q.xy.data(), lo, n, a.data(), Backend::Cpu);
      d.dropMany(q.xy.data(), lo, n, b.data(), Backend::Cuda);
      expectSameDrops(a, b, std::string(tool) + (bounded ? " bounded" : " unbounded"));
    }
  }
  for (const char* tool : {"bull:6:1", generalized}) {
    const MeshDrop d(part, Cutter::parse(tool));
    const testcases::LiftCase c = testcases::liftCase(d, 0.1);
    std::vector<std::vector<Vec3d>> a = c.passes, b = c.passes;
    const MeshLiftStats sa = liftOnMesh(d, c.layout, c.sharp, a, 0.001, Backend::Cpu);
    const MeshLiftStats sb = liftOnMesh(d, c.layout, c.sharp, b, 0.001, Backend::Cuda);
    EXPECT_GT(sa.lifted, 10u) << tool;
    EXPECT_EQ(sa.checked, sb.checked) << tool;
    EXPECT_EQ(sa.lifted, sb.lifted) << tool;
    EXPECT_EQ(sa.inserted, sb.inserted) << tool;
    EXPECT_EQ(sa.maxLift, sb.maxLift) << tool;
    ASSERT_EQ(a.size(), b.size());
    for (size_t p = 0; p < a.size(); ++p) {
      ASSERT_EQ(a[p].size(), b[p].size()) << tool << " pass " << p;
      for (size_t k = 0; k < a[p].size(); ++k) ASSERT_EQ(a[p][k], b[p][k]) << tool << " " << p;
    }
  }
}
