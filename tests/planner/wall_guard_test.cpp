// guardSteepJumps: with a vertical wall anywhere between two rays, no gouge-free CL point puts
// the cutter into the wall (guarantee (3) of gouge_free.h), while floors and gentle slopes keep
// their heights.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "core/cutter.h"
#include "planner/gouge_free.h"
#include "planner/linking.h"
#include "planner/stencil_maps.h"

using namespace voxcam;
using namespace voxcam::planner;

namespace {

// A step: floor z = 0 for x < xw, plateau z = 5 for x ≥ xw; NaN (air) for y > yAir.
HeightMap step(double s, double xw, double yAir) {
  HeightMap m(Vec2d(0, 0), s, 60, 40);
  for (int j = 0; j < m.ny; ++j)
    for (int i = 0; i < m.nx; ++i) {
      const Vec2d p = m.position(i, j);
      m.at(i, j) = p.y() > yAir ? NAN : (p.x() >= xw ? 5.0f : 0.0f);
    }
  return m;
}

}  // namespace

TEST(WallGuard, CutterNeverEntersAWallBetweenRays) {
  const double s = 0.25;
  for (const char* tool : {"flat:3", "ball:3", "bull:3:0.5"}) {
    for (double frac : {0.05, 0.37, 0.5, 0.93}) {
      const double xw = (24 + frac) * s, yAir = (30 + frac) * s;
      const HeightMap raw = step(s, xw, yAir);
      const Cutter c = Cutter::parse(tool);
      const DropKernel k = makeDropKernel(c, s, 4);
      const DropMap guarded(guardSteepJumps(raw, 2 * s), k);
      const DropMap plain(raw, k);
      // Guarantee (2): between rays a round cutter dips into a flat top by up to the height of its
      // profile at half a cell diagonal, R − √(R² − s²/2) for a ball; (3) adds no wall entry.
      const double R = c.radius(), sagitta = c.heightAt(s / std::sqrt(2.0));
      double worstGuarded = 0, worstPlain = 0;
      for (long long a = 8 * 4; a < 56 * 4; ++a)
        for (long long b = 8 * 4; b < 20 * 4; ++b) {
          const Vec2d p = guarded.positionOf(a, b);
          // Depth of the cutter inside the plateau: horizontal reach past the wall at tip z.
          // Penetration into the plateau {x ≥ xw, z < 5}: over the body's points at height t
          // above the tip (radius widthAt(t)), the larger of min(distance past the wall,
          // depth below the top).
          auto entry = [&](double z) {
            double worst = 0;
            for (int q = 0; q <= 400; ++q) {
              const double t = (5 - z) * q / 400.0;
              const double px = p.x() + std::min(R, c.widthAt(t));
              worst = std::max(worst, std::min(px - xw, 5 - (z + t)));
            }
            return worst;
          };
          worstGuarded = std::max(worstGuarded, entry(guarded.dropAt(a, b)));
          worstPlain = std::max(worstPlain, entry(plain.dropAt(a, b)));
        }
      EXPECT_LE(worstGuarded, sagitta + 1e-6) << tool << " frac " << frac;
      // Without the guard the same cutter does enter the wall (the test can fail).
      if (frac > 0.3 && frac < 0.9) {
        EXPECT_GT(worstPlain, 0.1 * s) << tool << " frac " << frac;
      }
    }
  }
}

TEST(WallGuard, AirNextToMaterialIsGuardedAndGentleSlopesAreUntouched) {
  const double s = 0.5;
  HeightMap m(Vec2d(0, 0), s, 20, 20);
  for (int j = 0; j < m.ny; ++j)
    for (int i = 0; i < m.nx; ++i) m.at(i, j) = i < 5 ? NAN : float(0.3 * s * i);  // 17° slope
  const HeightMap g = guardSteepJumps(m, 2 * s);
  for (int j = 0; j < m.ny; ++j) {
    EXPECT_TRUE(std::isnan(g.at(3, j)));
    EXPECT_FLOAT_EQ(g.at(4, j), m.at(5, j));  // air beside the part's edge takes its height
    for (int i = 5; i < m.nx; ++i) EXPECT_FLOAT_EQ(g.at(i, j), m.at(i, j));
  }
}

TEST(SteepSteps, ChordsOverADropOffBecomeStairs) {
  // Gouge-free points of a ball rolling off an edge: a chord between the last point on the top
  // and the first one below dips under the edge; the staircase never does.
  std::vector<Vec3d> pts = {{0, 0, 5}, {0.1, 0, 5}, {0.2, 0, 2}, {0.3, 0, 1.9}, {0.4, 0, 4}};
  EXPECT_EQ(staircaseSteepSteps(pts, 2.0), 2u);
  ASSERT_EQ(pts.size(), 7u);
  EXPECT_TRUE(pts[2].isApprox(Vec3d(0.2, 0, 5)));    // over first, then down
  EXPECT_TRUE(pts[3].isApprox(Vec3d(0.2, 0, 2)));
  EXPECT_TRUE(pts[5].isApprox(Vec3d(0.3, 0, 4)));    // up first, then over
  EXPECT_TRUE(pts[6].isApprox(Vec3d(0.4, 0, 4)));
  // Gentle steps stay chords.
  std::vector<Vec3d> gentle = {{0, 0, 0}, {0.1, 0, 0.15}, {0.2, 0, 0.1}};
  EXPECT_EQ(staircaseSteepSteps(gentle, 2.0), 0u);
  EXPECT_EQ(gentle.size(), 3u);
}

// guardSteepJumps' branch-free interior path gives the bounds-checked reference's map bit for
// bit (walls, air beside material, ±0 ties), at two thresholds.
TEST(WallGuard, InteriorPathMatchesTheReference) {
  const HeightMap top = testcases::mixedTopMap();
  for (const double jump : {0.2, 0.02}) {
    const HeightMap fast = guardSteepJumps(top, jump);
    const HeightMap ref = detail::guardSteepJumpsReference(top, jump);
    ASSERT_EQ(fast.z.size(), ref.z.size());
    size_t differ = 0, raised = 0;
    for (size_t c = 0; c < ref.z.size(); ++c) {
      differ += std::memcmp(&fast.z[c], &ref.z[c], sizeof(float)) != 0;
      raised += !(std::memcmp(&ref.z[c], &top.z[c], sizeof(float)) == 0);
    }
    EXPECT_EQ(differ, 0u) << "jump " << jump;
    EXPECT_GT(raised, ref.z.size() / 50) << "jump " << jump;  // the guard did change cells
  }
}
