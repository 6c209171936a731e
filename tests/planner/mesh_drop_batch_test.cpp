// MeshDrop::dropMany equals dropZ point by point (bit for bit), ball, flat and profile cutters
// (bull, vee, taper, generalized), with and without lower bounds; belowMany answers dropZ < level;
// and dropZ equals the drop over
// every triangle without culling; the batched
// liftOnMesh gives the passes of the serial algorithm it replaced (a copy of it is the reference
// here); bad input is an error. CUDA twins: planner_gpu_test.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "core/cutter.h"
#include "core/errors.h"
#include "planner/mesh_drop.h"
#include "planner/mesh_drop_cases.h"

using namespace voxcam;
using namespace voxcam::planner;
using namespace voxcam::planner::testcases;

namespace {

bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Bottom cone, torus and upper cone, all three pieces of eq. 4.7.
constexpr const char* kGeneralized =
    R"({"R1": 1, "R2": 1, "beta1_deg": 10, "beta2_deg": 20, "L": 3})";

// liftOnMesh before batching (one pass at a time, each drop on its own), kept as the oracle.
MeshLiftStats liftOnMeshSerial(const MeshDrop& drop, const HeightMap& layout,
                               const std::vector<uint8_t>& sharp,
                               std::vector<std::vector<Vec3d>>& passes, double chordTol) {
  const int nx = layout.nx, ny = layout.ny;
  const double rc = drop.radius() / layout.spacing + 1.0 + std::sqrt(0.5) + 1e-9;
  const int reach = int(std::ceil(rc));
  constexpr int kFar = 1 << 29;
  std::vector<int> rowDist(sharp.size(), kFar);
  for (int j = 0; j < ny; ++j) {
    int* d = rowDist.data() + size_t(nx) * size_t(j);
    const uint8_t* m = sharp.data() + size_t(nx) * size_t(j);
    int last = -kFar;
    for (int i = 0; i < nx; ++i) {
      if (m[i]) last = i;
      d[i] = i - last;
    }
    last = 2 * kFar;
    for (int i = nx - 1; i >= 0; --i) {
      if (m[i]) last = i;
      d[i] = std::min(d[i], last - i);
    }
  }
  std::vector<uint8_t> near(sharp.size(), 0);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      bool hit = false;
      for (int b = std::max(0, j - reach); b <= std::min(ny - 1, j + reach) && !hit; ++b) {
        const double h = rowDist[size_t(i) + size_t(nx) * size_t(b)];
        hit = h * h + double(b - j) * (b - j) <= rc * rc;
      }
      near[size_t(i) + size_t(nx) * size_t(j)] = hit;
    }
  auto isNear = [&](const Vec3d& q) {
    const int i = int(std::lround((q.x() - layout.origin.x()) / layout.spacing));
    const int j = int(std::lround((q.y() - layout.origin.y()) / layout.spacing));
    return i < 0 || j < 0 || i >= nx || j >= ny || near[size_t(i) + size_t(nx) * j];
  };
  MeshLiftStats st;
  for (std::vector<Vec3d>& pass : passes) {
    std::vector<uint8_t> flag(pass.size(), 0);
    for (size_t k = 0; k < pass.size(); ++k) {
      Vec3d& q = pass[k];
      if (!isNear(q)) continue;
      flag[k] = 1;
      ++st.checked;
      const double z = drop.dropZ(q.x(), q.y(), q.z());
      if (z > q.z() + 1e-6) ++st.lifted;
      st.maxLift = std::max(st.maxLift, z - q.z());
      q.z() = z;
    }
    std::vector<Vec3d> out;
    auto refine = [&](auto&& self, const Vec3d& a, const Vec3d& b, int depth) -> void {
      const Vec3d m = 0.5 * (a + b);
      const double z = drop.dropZ(m.x(), m.y(), m.z() + chordTol);
      if (z <= m.z() + chordTol) return;
      const Vec3d mid(m.x(), m.y(), z);
      if (depth > 1) self(self, a, mid, depth - 1);
      out.push_back(mid);
      ++st.inserted;
      if (depth > 1) self(self, mid, b, depth - 1);
    };
    auto slope = [&](size_t k) {
      const double l = (pass[k].head<2>() - pass[k - 1].head<2>()).norm();
      return l > 0 ? (pass[k].z() - pass[k - 1].z()) / l : 0.0;
    };
    for (size_t k = 0; k < pass.size(); ++k) {
      if (k > 0 && (flag[k - 1] || flag[k])) {
        const double L = (pass[k].head<2>() - pass[k - 1].head<2>()).norm();
        const double s = slope(k);
        const double bend = std::max(k >= 2 ? slope(k - 1) - s : kInf,
                                     k + 1 < pass.size() ? s - slope(k + 1) : kInf);
        if (bend * L > chordTol) refine(refine, pass[k - 1], pass[k], 4);
      }
      out.push_back(pass[k]);
    }
    pass.swap(out);
  }
  return st;
}

}  // namespace

TEST(MeshDropBatch, CpuBatchEqualsDropZ) {
  const Mesh part = freeformPart(60);
  const DropQueries q = randomQueries(3000, 17);
  const size_t n = q.atLeast.size();
  for (const char* tool : {"ball:3", "flat:4", "ball:1", "bull:6:1", "vee:4:90", kGeneralized}) {
    const MeshDrop d(part, Cutter::parse(tool));
    for (bool bounded : {false, true}) {
      std::vector<double> z(n);
      d.dropMany(q.xy.data(), bounded ? q.atLeast.data() : nullptr, n, z.data(), Backend::Cpu);
      size_t onMesh = 0;
      for (size_t k = 0; k < n; ++k) {
        const double ref = d.dropZ(q.xy[2 * k], q.xy[2 * k + 1], bounded ? q.atLeast[k] : -kInf);
        ASSERT_TRUE(sameBits(z[k], ref)) << tool << " " << k << ": " << z[k] << " vs " << ref;
        onMesh += std::isfinite(z[k]) && (!bounded || z[k] > q.atLeast[k]);
      }
      EXPECT_GT(onMesh, n / 3) << tool;  // most points really touch the mesh
    }
  }
}

// belowMany (the contours' bisection question) answers dropZ(x, y) < level point by point: at
// levels around each drop, on it exactly (not below) and one ulp either side.
TEST(MeshDropBatch, BelowManyAnswersDropZBelowLevel) {
  const Mesh part = freeformPart(60);
  const DropQueries q = randomQueries(1500, 23);
  const size_t n = q.atLeast.size();
  for (const char* tool : {"ball:3", "flat:4", "bull:6:1", kGeneralized}) {
    const MeshDrop d(part, Cutter::parse(tool));
    std::vector<double> xy, level;
    std::vector<uint8_t> want;
    for (size_t k = 0; k < n; ++k) {
      const double z = d.dropZ(q.xy[2 * k], q.xy[2 * k + 1]);
      const double off = 0.3 * double(k % 7) - 0.9;  // some levels far above, some far below
      for (double lv : {z, std::nextafter(z, kInf), std::nextafter(z, -kInf), z + off}) {
        if (!std::isfinite(lv)) continue;
        xy.push_back(q.xy[2 * k]), xy.push_back(q.xy[2 * k + 1]);
        level.push_back(lv);
        want.push_back(z < lv);
      }
    }
    std::vector<uint8_t> got(level.size(), 2);
    d.belowMany(xy.data(), level.data(), level.size(), got.data(), Backend::Cpu);
    size_t below = 0;
    for (size_t k = 0; k < level.size(); ++k) {
      ASSERT_EQ(got[k], want[k]) << tool << " " << k << ": level " << level[k];
      below += got[k];
    }
    EXPECT_GT(below, level.size() / 4) << tool;
    EXPECT_LT(below, 3 * level.size() / 4) << tool;
  }
}

// The drop over every up-facing triangle with no culling at all (MeshDrop's triangles, made as its
// constructor makes them): the bucket, block and slab skips of dropZ must never lose a contact.
double dropOnEveryTriangle(const Mesh& mesh, const Cutter& cutter, double x, double y,
                           double atLeast) {
  detail::MeshDropView view;
  view.shape = detail::meshDropShape(cutter);
  view.profile = detail::meshDropProfile(cutter);
  view.radius = cutter.radius();
  double best = atLeast;
  for (size_t f = 0; f < mesh.size(); ++f) {
    const Vec3d a = mesh.corner(f, 0), b = mesh.corner(f, 1), c = mesh.corner(f, 2);
    Vec3d n = (b - a).cross(c - a);
    const double len = n.norm();
    if (!(len > 0)) continue;
    n /= len;
    if (n.z() < -1e-9) continue;
    if (!(n.z() > 1e-12)) n = Vec3d::Zero();
    detail::MeshDropTri t{};
    t.ax = a.x(), t.ay = a.y(), t.az = a.z(), t.bx = b.x(), t.by = b.y(), t.bz = b.z();
    t.cx = c.x(), t.cy = c.y(), t.cz = c.z(), t.nx = n.x(), t.ny = n.y(), t.nz = n.z();
    best = detail::triDropFor(view, t, x, y, best);
  }
  return best;
}

TEST(MeshDropBatch, CulledDropEqualsTheDropOnEveryTriangle) {
  const Mesh part = freeformPart(24);
  const DropQueries q = randomQueries(400, 5);
  for (const char* tool : {"ball:3", "ball:1", "flat:4", "bull:6:1", "bull:2:0.5", "vee:4:90",
                           "taper:4:1:20", kGeneralized}) {
    const Cutter cutter = Cutter::parse(tool);
    const MeshDrop d(part, cutter);
    for (size_t k = 0; k < q.atLeast.size(); ++k)
      for (double lo : {-kInf, q.atLeast[k]}) {
        const double x = q.xy[2 * k], y = q.xy[2 * k + 1];
        const double ref = dropOnEveryTriangle(part, cutter, x, y, lo);
        const double z = d.dropZ(x, y, lo);
        ASSERT_TRUE(sameBits(z, ref)) << tool << " " << k << ": " << z << " vs " << ref;
      }
  }
}

TEST(MeshDropBatch, BatchedLiftGivesTheSerialPasses) {
  const Mesh part = freeformPart(50);
  for (const char* tool : {"ball:3", "flat:2", "bull:6:1"}) {
    const MeshDrop d(part, Cutter::parse(tool));
    const LiftCase c = liftCase(d, 0.1);
    std::vector<std::vector<Vec3d>> a = c.passes, b = c.passes;
    const MeshLiftStats sa = liftOnMesh(d, c.layout, c.sharp, a, 0.001, Backend::Cpu);
    const MeshLiftStats sb = liftOnMeshSerial(d, c.layout, c.sharp, b, 0.001);
    EXPECT_GT(sa.checked, 100u) << tool;
    EXPECT_GT(sa.lifted, 10u) << tool;
    EXPECT_GT(sa.inserted, 10u) << tool;
    EXPECT_EQ(sa.checked, sb.checked);
    EXPECT_EQ(sa.lifted, sb.lifted);
    EXPECT_EQ(sa.inserted, sb.inserted);
    EXPECT_EQ(sa.maxLift, sb.maxLift);
    ASSERT_EQ(a.size(), b.size());
    for (size_t p = 0; p < a.size(); ++p) {
      ASSERT_EQ(a[p].size(), b[p].size()) << tool << " pass " << p;
      for (size_t k = 0; k < a[p].size(); ++k) ASSERT_EQ(a[p][k], b[p][k]) << tool << " " << p;
    }
  }
}

TEST(MeshDropBatch, BadInputIsAnError) {
  const Mesh part = freeformPart(10);
  const MeshDrop d(part, Cutter::parse("ball:2"));
  double xy[4] = {1, 2, std::nan(""), 3}, z[2];
  EXPECT_THROW(d.dropMany(xy, nullptr, 2, z, Backend::Cpu), InputError);
  xy[2] = HUGE_VAL;
  EXPECT_THROW(d.dropMany(xy, nullptr, 2, z, Backend::Cpu), InputError);
  xy[2] = 4;
  const double lo[2] = {0, std::nan("")};
  EXPECT_THROW(d.dropMany(xy, lo, 2, z, Backend::Cpu), InputError);
  EXPECT_THROW(d.dropMany(nullptr, nullptr, 2, z, Backend::Cpu), InputError);
  d.dropMany(nullptr, nullptr, 0, nullptr, Backend::Cpu);  // an empty batch is fine
  // Far points find no triangle: -inf, or the bound.
  const double far[4] = {1e300, -1e300, -4e9, 5};
  const double bound[2] = {-kInf, 7};
  d.dropMany(far, bound, 2, z, Backend::Cpu);
  EXPECT_EQ(z[0], -kInf);
  EXPECT_EQ(z[1], 7);
  if (!cudaAvailable()) {
    EXPECT_THROW(d.dropMany(xy, nullptr, 2, z, Backend::Cuda), UsageError);
  }
  // The sharp-cell mask must cover the layout.
  const LiftCase c = liftCase(d, 0.5);
  std::vector<std::vector<Vec3d>> passes = c.passes;
  std::vector<uint8_t> shortMask(c.sharp.begin(), c.sharp.end() - 1);
  EXPECT_THROW(liftOnMesh(d, c.layout, shortMask, passes, 0.001, Backend::Cpu), InputError);
}
