// The weighted selection behind the measurement's p95 figures (simulator/measure_stats.h) against
// a full sort: smooth data, a floor of exact ties, a cluster far narrower than the first round's
// bins (several rounds), a filter, and count weights (the scallop seed cut-off).
#include "simulator/measure_stats.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <utility>
#include <vector>

namespace voxcam::simulator::detail {
namespace {

// The smallest value whose cumulative weight in ascending order reaches `target`, by full sort.
double bySort(const std::vector<double>& x, const std::vector<double>& w,
              const std::vector<char>& keep, double target) {
  std::vector<std::pair<double, double>> v;
  for (size_t i = 0; i < x.size(); ++i)
    if (keep[i]) v.emplace_back(x[i], w[i]);
  std::sort(v.begin(), v.end());
  double acc = 0;
  for (const auto& [xi, wi] : v) {
    acc += wi;
    if (acc >= target) return xi;
  }
  return -1;
}

struct Data {
  std::vector<double> x, w;
  std::vector<char> keep;
  double lo = 1e300, hi = -1e300, total = 0;
  void finish() {
    for (size_t i = 0; i < x.size(); ++i)
      if (keep[i]) {
        lo = std::min(lo, x[i]);
        hi = std::max(hi, x[i]);
        total += w[i];
      }
  }
};

Data make(int kind, size_t n, uint32_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  Data d;
  d.x.resize(n);
  d.w.resize(n);
  d.keep.resize(n, 1);
  for (size_t i = 0; i < n; ++i) {
    const double r = u(rng);
    switch (kind) {
      case 0:
        d.x[i] = 0.02 * r * r;
        break;  // smooth
      case 1:
        d.x[i] = r < 0.97 ? 0.0 : 0.01 * u(rng);
        break;  // a floor of exact zeros
      case 2:
        d.x[i] = r < 0.9 ? 1e-3 + 1e-12 * u(rng) : u(rng);
        break;  // a narrow cluster
      default:
        d.x[i] = std::round(50 * r) / 50;
        break;  // 51 tied levels
    }
    d.w[i] = kind == 3 ? 1.0 : 0.5 + u(rng);
    if (kind == 0) d.keep[i] = (i % 7) != 3;
  }
  d.finish();
  return d;
}

TEST(MeasureStats, WeightedSelectMatchesAFullSort) {
  for (int kind = 0; kind < 4; ++kind)
    for (const size_t n : {size_t(1), size_t(1000), size_t(300000)}) {
      const Data d = make(kind, n, uint32_t(11 + kind));
      for (const double frac : {0.0, 0.5, 0.95, 0.999, 1.0}) {
        const double target =
            kind == 3 ? std::max(1.0, std::floor(frac * double(n))) : frac * d.total;
        const double want = bySort(d.x, d.w, d.keep, target);
        const double got = weightedSelect(
            n, [&](size_t i) { return d.keep[i] != 0; }, [&](size_t i) { return d.x[i]; },
            [&](size_t i) { return d.w[i]; }, d.lo, d.hi, target, -1.0);
        // At target = total the two summation orders may round apart: then either is right.
        if (frac == 1.0 && (got == -1.0 || want == -1.0)) continue;
        EXPECT_EQ(got, want) << "kind " << kind << " n " << n << " frac " << frac;
      }
    }
}

// The narrow cluster needs more than one round: 270,000 samples within 1e-12 mm of each other,
// inside one bin of the first round's 2048 over [0, 1].
TEST(MeasureStats, NarrowClusterResolvedToTheSample) {
  const Data d = make(2, 300000, 5);
  const double target = 0.5 * d.total;
  const double got = weightedSelect(
      d.x.size(), [](size_t) { return true; }, [&](size_t i) { return d.x[i]; },
      [&](size_t i) { return d.w[i]; }, d.lo, d.hi, target, -1.0);
  EXPECT_EQ(got, bySort(d.x, d.w, d.keep, target));
  EXPECT_GT(got, 1e-3);
  EXPECT_LT(got, 1e-3 + 1e-12);
}

}  // namespace
}  // namespace voxcam::simulator::detail
