// The HD tool shape and swept distance (removal_impl.h) against core::Cutter, for every preset:
// the static SDF agrees with Cutter::signedDistanceLocal, and the swept distance of a straight
// motion (closed forms and golden section) agrees with a brute-force minimum over dense poses.
#include <gtest/gtest.h>

#include <random>

#include "core/cutter.h"
#include "simulator/removal.h"

namespace voxcam::simulator {
namespace {

std::vector<std::pair<std::string, Cutter>> cutters() {
  Cutter shankNarrow = Cutter::flat(6);
  shankNarrow.setFluteLength(8);
  shankNarrow.setShank(2, 30);
  Cutter shankWide = Cutter::ball(3);
  shankWide.setFluteLength(6);
  shankWide.setShank(3, 30);
  return {{"flat", Cutter::flat(6)},         {"ball", Cutter::ball(6)},
          {"bull", Cutter::bull(6, 1)},      {"vee", Cutter::vee(6, 90)},
          {"taper", Cutter::taper(6, 1, 20)}, {"drill", Cutter::drill(5)},
          {"shank<flutes", shankNarrow},     {"shank>flutes", shankWide}};
}

TEST(ToolShape, StaticDistanceMatchesTheCutter) {
  std::mt19937 rng(1);
  for (const auto& [name, c] : cutters()) {
    const ToolShape s = makeToolShape(c, 0.5);
    EXPECT_NEAR(s.p3r, c.radius(), 1e-12) << name;
    EXPECT_NEAR(s.p3z, c.profileHeight(), 1e-9) << name;
    std::uniform_real_distribution<double> ur(0, c.radius() * 1.6), uz(-1, c.length() + 2);
    for (int i = 0; i < 4000; ++i) {
      const double r = ur(rng), z = uz(rng);
      const double ours =
          std::min(detail::pieceSdf(s, 0, r, z, 0), detail::pieceSdf(s, 1, r, z, 0));
      const double ref = c.signedDistanceLocal(r, z);
      // Outside: exact. Inside: same sign (the pieces overlap, so depth may differ slightly
      // far from the ramp, never its sign).
      if (ref > 1e-9) {
        ASSERT_NEAR(ours, ref, 1e-9) << name << " r " << r << " z " << z;
      } else if (ref < -1e-9) {
        // Inside: min of the pieces' SDFs is never deeper than the truth, and exact away from
        // the flute/shank junction (where the union has an inner edge).
        ASSERT_LT(ours, 0) << name << " r " << r << " z " << z;
        ASSERT_GE(ours, ref - 1e-9) << name << " r " << r << " z " << z;
        if (ref > -0.2 && std::abs(z - s.fluteTop) > 0.7) {
          ASSERT_NEAR(ours, ref, 1e-9) << name << " r " << r << " z " << z;
        }
      }
    }
  }
}

TEST(ToolShape, SweptDistanceMatchesDensePoses) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-1, 1);
  const double voxel = 0.05, w = 0.1;
  for (const auto& [name, c] : cutters()) {
    const ToolShape s = makeToolShape(c, 0.5);
    for (int seg = 0; seg < 24; ++seg) {
      detail::CutPrimitive p{};
      p.a = 0;
      p.ca = 1;
      p.sa = 0;
      const Vec3d a(3 * u(rng), 3 * u(rng), 2 * u(rng));
      Vec3d d(4 * u(rng), 4 * u(rng), 2 * u(rng));
      if (seg % 4 == 0) d.z() = 0;              // horizontal closed form
      if (seg % 4 == 1) d.x() = d.y() = 0;      // vertical closed form
      const Vec3d b = a + d;
      for (int k = 0; k < 3; ++k) {
        p.p0[k] = a[k];
        p.p1[k] = b[k];
      }
      for (int i = 0; i < 40; ++i) {
        // Points near the swept surface, where the value matters.
        const double t0 = 0.5 + 0.5 * u(rng);
        const Vec3d onPath = a + t0 * d;
        const Vec3d q = onPath + Vec3d(c.radius() * u(rng) * 1.3, c.radius() * u(rng) * 1.3,
                                       c.profileHeight() * (0.5 + u(rng)));
        double dc, ds;
        const double ours = detail::sweptDistance(s, p, 1, 0, q.x(), q.y(), q.z(), -w, w,
                                                  detail::voxelTolerance(voxel), &dc, &ds);
        double ref = 1e30;
        const int n = 8000;
        for (int k = 0; k <= n; ++k) {
          const Vec3d tip = a + (double(k) / n) * d;
          ref = std::min(ref, c.signedDistance(q, tip));
        }
        ref = std::clamp(ref, -w, w);
        // Dense poses are at most |d|/(2n) from the true minimiser: within that plus the
        // golden-section tolerance, and never below the truth by more than the pose spacing.
        const double slack = d.norm() / (2.0 * n) + detail::voxelTolerance(voxel) + 1e-9;
        if (ref > -w + 1e-6) {
          ASSERT_NEAR(ours, ref, slack) << name << " seg " << seg << " point " << i;
        } else {
          ASSERT_LT(ours, -w + 0.2 * w) << name;  // deep inside: inside for both
        }
      }
    }
  }
}

}  // namespace
}  // namespace voxcam::simulator
