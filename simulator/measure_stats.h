#pragma once
// The measurement's statistics passes (measure.cpp): fixed blocks of samples on all threads, and
// the weighted selection behind the p95 figures and the scallop seed cut-off. Header-only
// templates (the value, weight and filter are lambdas over the sample array); tested on their
// own in tests/simulator/measure_stats_test.cpp.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace voxcam::simulator::detail {

inline constexpr double kHuge = 1e300;

// Samples per block of the parallel statistics passes. Fixed, so that every sum (joined in block
// order) is the same whatever the thread count.
inline constexpr size_t kStatBlk = size_t(1) << 15;

// f(block, first, end) for the blocks of [0, n) on all threads.
template <typename F>
void forBlocks(size_t n, F&& f) {
  const int64_t nb = int64_t((n + kStatBlk - 1) / kStatBlk);
#pragma omp parallel for schedule(dynamic, 1)
  for (int64_t b = 0; b < nb; ++b)
    f(size_t(b), size_t(b) * kStatBlk, std::min(n, size_t(b + 1) * kStatBlk));
}

// Weighted selection: the smallest value x = val(i) of the kept samples (keep(i)) whose cumulative
// weight wt(i) in ascending order of value reaches `target`; every kept value lies in [lo, hi].
// `none` when the weights never reach it (rounding at target = total).
//
// Why not a sort or a quickselect of a copied (value, weight) list: on CUDA the list build and the
// serial selection were the largest host costs of a 1M-sample measurement. Here each round bins
// the kept values inside the window (kBins equal bins, per block in parallel, joined in block
// order) and narrows the window to the bin where the cumulative weight crosses the target. The
// bins are exact half-open intervals [e_k, e_k+1) (the index from the formula is corrected
// against the edges), so the next window holds exactly that bin's samples. A window of one value
// (ties: a floor of exact zeros) or of few samples (then gathered and sorted) ends it; smooth
// data ends in one or two rounds.
template <typename Keep, typename Val, typename Wt>
double weightedSelect(size_t n, Keep&& keep, Val&& val, Wt&& wt, double lo, double hi,
                      double target, double none) {
  constexpr int kBins = 2048;
  constexpr size_t kSortBelow = 1 << 15;
  const size_t nb = (n + kStatBlk - 1) / kStatBlk;
  double acc = 0;    // weight of the kept values below the window
  bool hiIn = true;  // the window is [lo, hi] (else [lo, hi))
  std::vector<double> edge(kBins + 1);
  struct Hist {
    std::vector<double> w;
    std::vector<uint32_t> c;
    double mn = kHuge, mx = -kHuge;
  };
  std::vector<Hist> hs(nb);
  for (int round = 0;; ++round) {
    const bool flat = !(hi > lo);
    for (int k = 0; k <= kBins; ++k) edge[size_t(k)] = lo + (hi - lo) * (double(k) / kBins);
    edge[kBins] = hi;
    const double inv = flat ? 0.0 : kBins / (hi - lo);
    auto inWindow = [&](double x) { return x >= lo && (x < hi || (hiIn && x == hi)); };
    auto binOf = [&](double x) {
      int k = std::clamp(int((x - lo) * inv), 0, kBins - 1);
      while (k > 0 && x < edge[size_t(k)]) --k;
      while (k < kBins - 1 && x >= edge[size_t(k) + 1]) ++k;
      return size_t(k);
    };
    forBlocks(n, [&](size_t bi, size_t i0, size_t i1) {
      Hist& H = hs[bi];
      H.w.assign(kBins, 0);
      H.c.assign(kBins, 0);
      double mn = kHuge, mx = -kHuge;
      for (size_t i = i0; i < i1; ++i) {
        if (!keep(i)) continue;
        const double x = val(i);
        if (!inWindow(x)) continue;
        const size_t k = binOf(x);
        H.w[k] += wt(i);
        ++H.c[k];
        mn = std::min(mn, x);
        mx = std::max(mx, x);
      }
      H.mn = mn;
      H.mx = mx;
    });
    std::vector<double> W(kBins, 0);
    std::vector<size_t> C(kBins, 0);
    double mn = kHuge, mx = -kHuge;
    for (const Hist& H : hs) {
      for (size_t k = 0; k < size_t(kBins); ++k) {
        W[k] += H.w[k];
        C[k] += H.c[k];
      }
      mn = std::min(mn, H.mn);
      mx = std::max(mx, H.mx);
    }
    size_t b = size_t(kBins);
    double below = acc;
    for (size_t k = 0; k < size_t(kBins); ++k) {
      if (C[k] > 0 && below + W[k] >= target) {
        b = k;
        break;
      }
      below += W[k];
    }
    if (b == size_t(kBins)) return none;
    if (!(mx > mn)) return mn;  // one value in the window: it is the answer
    acc = below;
    if (C[b] > kSortBelow && round < 6) {
      lo = edge[b];
      hiIn = hiIn && b == size_t(kBins) - 1;
      hi = edge[b + 1];
      continue;
    }
    // Few samples (or the last round): gather the bin, in block order, and walk it sorted.
    std::vector<std::vector<std::pair<double, double>>> part(nb);
    forBlocks(n, [&](size_t bi, size_t i0, size_t i1) {
      for (size_t i = i0; i < i1; ++i) {
        if (!keep(i)) continue;
        const double x = val(i);
        if (inWindow(x) && binOf(x) == b) part[bi].emplace_back(x, wt(i));
      }
    });
    std::vector<std::pair<double, double>> v;
    v.reserve(C[b]);
    for (const auto& q : part) v.insert(v.end(), q.begin(), q.end());
    std::sort(v.begin(), v.end());
    for (const auto& [x, w] : v) {
      acc += w;
      if (acc >= target) return x;
    }
    return v.empty() ? none : v.back().first;
  }
}

}  // namespace voxcam::simulator::detail
