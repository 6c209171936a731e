// The shared per-sample evaluation (measure_impl.h) with the CUDA kernel's bounded lists, run on
// the host: the same readings as the CPU path wherever the lists suffice, overflow flagged where
// they do not (the kernel then re-runs the sample with larger lists, finally the host), and the
// device's sort giving std::sort's order. Catches list-discipline bugs without a device.
#include "simulator/measure_impl.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <utility>
#include <vector>

#include "simulator/measure.h"
#include "tests/simulator/measure_test_util.h"

namespace voxcam::simulator {
namespace {

TEST(MeasureImpl, SpanListSortsLikeStdSort) {
  std::mt19937 rng(3);
  for (const int n : {0, 1, 5, 32, 33, 100, 1000}) {
    std::vector<double> d(size_t(std::max(n, 1)));
    std::vector<uint32_t> p(size_t(std::max(n, 1)));
    bool overflow = false;
    detail::SpanList l{d.data(), p.data(), 0, n, &overflow};
    std::vector<std::pair<double, uint32_t>> ref;
    std::uniform_int_distribution<int> ud(0, 9);  // many equal distances: the index decides
    for (int i = 0; i < n; ++i) {
      const double dd = 0.1 * ud(rng);
      const uint32_t pp = uint32_t((i * 7919) % 10007);
      l.push(dd, pp);
      ref.emplace_back(dd, pp);
    }
    EXPECT_FALSE(overflow);
    l.push(0, 0);  // one more than the capacity
    EXPECT_TRUE(overflow);
    EXPECT_EQ(l.size(), n);
    l.sort();
    std::sort(ref.begin(), ref.end());
    for (int i = 0; i < n; ++i) {
      EXPECT_EQ(l.dAt(i), ref[size_t(i)].first) << n << " " << i;
      EXPECT_EQ(l.pAt(i), ref[size_t(i)].second) << n << " " << i;
    }
  }
}

// Samples of three accuracy cases (3-axis plunge, sphere; 4-axis cylinder, whose fine rotary
// sub-steps keep thousands of primitives): the kernel's tier-1 lists (32 / 32) and tier-2 lists
// (1024 / 16384) either overflow or give the CPU path's reading bit for bit.
TEST(MeasureImpl, BoundedListsGiveTheCpuReadings) {
  const double voxel = 0.1;
  for (int which = 0; which < 3; ++which) {
    const testutil::AccuracyCase c = which == 0   ? testutil::plungeCase(voxel, 0.37)
                                     : which == 1 ? testutil::sphereCase(voxel, 0.37)
                                                  : testutil::fourAxisCase(voxel, 0.37);
    const size_t stride = which == 2 ? 41 : 3;
    const testutil::Cut cut(c.prog, c.tool, c.blank, voxel, c.part, c.mo);
    const SampleVector S = cut.measurer->sampleSurface();
    size_t over1 = 0, over2 = 0, diff = 0;
    for (size_t i = 0; i < S.size(); i += stride) {
      const PointDeviation ref = cut.measurer->alongNormal(S[i].p, S[i].n);
      for (const auto& [km, kp] : {std::pair{32, 32}, std::pair{1024, 16384}}) {
        bool overflow = false;
        const PointDeviation b =
            cut.measurer->alongNormalBounded(S[i].p, S[i].n, km, kp, &overflow);
        if (overflow) {
          ++(km == 32 ? over1 : over2);
          continue;
        }
        if (b.deviation != ref.deviation || b.move != ref.move || b.touched != ref.touched ||
            b.exact != ref.exact)
          ++diff;
      }
    }
    std::printf("case %d: %zu samples checked, tier-1 overflow %zu, tier-2 overflow %zu\n", which,
                (S.size() + stride - 1) / stride, over1, over2);
    EXPECT_EQ(diff, 0u);
    EXPECT_EQ(over2, 0u);
    if (which < 2) {
      EXPECT_EQ(over1, 0u);  // tier 1 holds these 3-axis programs
    }
  }
}

// The residual p95 (weighted quickselect in measure.cpp) against a full sort of the samples.
TEST(MeasureImpl, ResidualP95MatchesAFullSort) {
  const double voxel = 0.1;
  const testutil::AccuracyCase c = testutil::ballScallopCase(voxel, 0.37);
  const testutil::Cut cut(c.prog, c.tool, c.blank, voxel, c.part, c.mo);
  const Measurement m = cut.measurer->run();
  std::vector<std::pair<double, double>> vw;
  double sw = 0;
  for (const SurfaceSample& s : m.samples) {
    vw.emplace_back(std::max(0.0, s.deviation), s.weight);
    sw += s.weight;
  }
  std::sort(vw.begin(), vw.end());
  double acc = 0, p95 = vw.back().first;
  for (const auto& [val, wt] : vw) {
    acc += wt;
    if (acc >= 0.95 * sw) {
      p95 = val;
      break;
    }
  }
  std::printf("residual p95 %.9f (full sort %.9f) over %zu samples\n", m.residual.p95, p95,
              vw.size());
  EXPECT_NEAR(m.residual.p95, p95, 1e-12);
  EXPECT_GT(p95, 0.0);
}

}  // namespace
}  // namespace voxcam::simulator
