#include "planner/relief/grid_drop.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/errors.h"

namespace voxcam::relief {

GridDrop::GridDrop(const FieldGrid& f, const Cutter& c, double shrink) : f_(f) {
  if (!(f.sx > 0) || !(f.sv > 0)) throw InternalError("GridDrop needs positive cell sizes");
  const double rt = c.radius() + shrink;
  // One half-size for both axes (the larger count); cells beyond the radius hold +inf.
  rc_ = int(std::floor(rt / std::min(f.sx, f.sv) + 1e-9));
  const int w = 2 * rc_ + 1;
  h_.assign(size_t(w) * size_t(w), std::numeric_limits<float>::infinity());
  halfW_.assign(size_t(w), -1);
  for (int dj = -rc_; dj <= rc_; ++dj)
    for (int di = -rc_; di <= rc_; ++di) {
      const double r = std::hypot(di * f.sx, dj * f.sv);
      if (r > rt * (1 + 1e-12)) continue;
      const double hv = c.heightAt(std::clamp(r - shrink, 0.0, c.radius()));
      float hf = float(hv);
      if (double(hf) > hv) hf = std::nextafter(hf, -std::numeric_limits<float>::infinity());
      h_[size_t(di + rc_) + size_t(w) * size_t(dj + rc_)] = hf;
      halfW_[size_t(dj + rc_)] = std::max(halfW_[size_t(dj + rc_)], std::abs(di));
    }
  hw_ = w + 2 * kB;
  hpad_.assign(size_t(hw_) * size_t(w), std::numeric_limits<float>::infinity());
  for (int dj = 0; dj < w; ++dj)
    for (int di = 0; di < w; ++di)
      hpad_[size_t(di + kB) + size_t(hw_) * size_t(dj)] = h_[size_t(di) + size_t(w) * size_t(dj)];
  bx_ = (f.nx + kB - 1) / kB;
  by_ = (f.nv + kB - 1) / kB;
  bmax_.assign(size_t(bx_) * size_t(by_), -std::numeric_limits<float>::infinity());
  pitch_ = bx_ * kB;
  zpad_.assign(size_t(pitch_) * size_t(f.nv), -1e30f);
  for (int j = 0; j < f.nv; ++j)
    for (int i = 0; i < f.nx; ++i) {
      float& b = bmax_[size_t(i / kB) + size_t(bx_) * size_t(j / kB)];
      b = std::max(b, f.at(i, j));
      zpad_[size_t(i) + size_t(pitch_) * size_t(j)] = f.at(i, j);
    }
  gx_ = (bx_ + kG - 1) / kG;
  gmax_.assign(size_t(gx_) * size_t(by_), -std::numeric_limits<float>::infinity());
  for (int bj = 0; bj < by_; ++bj)
    for (int bi = 0; bi < bx_; ++bi) {
      float& g = gmax_[size_t(bi / kG) + size_t(gx_) * size_t(bj)];
      g = std::max(g, bmax_[size_t(bi) + size_t(bx_) * size_t(bj)]);
    }
  // Any footprint cell of a centre in block b lies within rc_ cells of it: blocks b ± (rc_/kB + 1).
  const int wb = rc_ / kB + 1;
  std::vector<float> rowMax(bmax_.size(), -std::numeric_limits<float>::infinity());
  for (int bj = 0; bj < by_; ++bj)
    for (int bi = 0; bi < bx_; ++bi) {
      float m = -std::numeric_limits<float>::infinity();
      for (int k = std::max(0, bi - wb); k <= std::min(bx_ - 1, bi + wb); ++k)
        m = std::max(m, bmax_[size_t(k) + size_t(bx_) * size_t(bj)]);
      rowMax[size_t(bi) + size_t(bx_) * size_t(bj)] = m;
    }
  winMax_.assign(bmax_.size(), -std::numeric_limits<float>::infinity());
  for (int bj = 0; bj < by_; ++bj)
    for (int bi = 0; bi < bx_; ++bi) {
      float m = -std::numeric_limits<float>::infinity();
      for (int k = std::max(0, bj - wb); k <= std::min(by_ - 1, bj + wb); ++k)
        m = std::max(m, rowMax[size_t(bi) + size_t(bx_) * size_t(k)]);
      winMax_[size_t(bi) + size_t(bx_) * size_t(bj)] = m;
    }
  ringMin_.assign(size_t(rc_) + 2, std::numeric_limits<float>::infinity());
  for (int dj = -rc_; dj <= rc_; ++dj)
    for (int di = -rc_; di <= rc_; ++di) {
      const size_t k = size_t(std::max(std::abs(di), std::abs(dj)));
      ringMin_[k] = std::min(ringMin_[k], h(di, dj));
    }
  for (int k = rc_; k >= 0; --k) ringMin_[size_t(k)] = std::min(ringMin_[size_t(k)], ringMin_[size_t(k) + 1]);
}

// The 8-lane block loops are most of the relief's CPU time: an AVX2 clone where the CPU has it
// (max and subtract only, so both clones give the same bits). GCC only: clang refuses to
// multiversion a function the header's inline overload already used (the fuzz build is clang).
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define VOXCAM_AVX2_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define VOXCAM_AVX2_CLONES
#endif
VOXCAM_AVX2_CLONES float GridDrop::tipZ(int ci, int cj, int& hi, int& hj) const {
  constexpr float kNone = -1e30f;
  float best = kNone;
  int bestI = hi, bestJ = hj;
  auto tryCell = [&](int i, int j) {
    const int di = i - ci, dj = j - cj;
    if (i < 0 || j < 0 || i >= f_.nx || j >= f_.nv || std::abs(di) > rc_ || std::abs(dj) > rc_)
      return;
    const float v = f_.at(i, j) - h(di, dj);
    if (v > best) {
      best = v;
      bestI = i;
      bestJ = j;
    }
  };
  tryCell(ci, cj);
  tryCell(hi, hj);
  // Cells k or more out hold z ≤ top and h ≥ ringMin_[k]: none beats best once ringMin_[k] ≥
  // top − best (exact in double; rounding z − h to float is monotone, so the float value cannot
  // exceed best either).
  int reach = rc_;
  if (best > kNone) {
    const int bi = std::clamp(ci / kB, 0, bx_ - 1), bj = std::clamp(cj / kB, 0, by_ - 1);
    const double d =
        double(winMax_[size_t(bi) + size_t(bx_) * size_t(bj)]) - double(best);
    const auto k = std::lower_bound(ringMin_.begin() + 1, ringMin_.end(), d,
                                    [](float a, double b) { return double(a) < b; });
    reach = std::min(rc_, int(k - ringMin_.begin()) - 1);
  }
  const int i0 = std::max(0, ci - reach), i1 = std::min(f_.nx - 1, ci + reach);
  const int j0 = std::max(0, cj - reach), j1 = std::min(f_.nv - 1, cj + reach);
  if (i0 > i1 || j0 > j1) {  // nothing in reach can beat best (kNone: no material at all)
    hi = bestI;
    hj = bestJ;
    return best;
  }
  for (int bj = j0 / kB; bj <= j1 / kB; ++bj) {
    const int y0 = bj * kB, y1 = std::min(f_.nv - 1, y0 + kB - 1);
    const int ny = std::clamp(cj, y0, y1);  // nearest row of the block
    if (std::abs(ny - cj) > rc_) continue;
    for (int bi = i0 / kB; bi <= i1 / kB; ++bi) {
      // At the first block of a group of kG in this row: the group's bound (its highest z less
      // the cutter height at its nearest cell) skips all of them at once. A skipped block would
      // fail its own bound too, and the blocks are still visited in the same order: the same
      // result and the same cell (hi, hj) as block by block.
      if (bi == i0 / kB || bi % kG == 0) {
        const int g = bi / kG;
        const int gx0 = g * kG * kB, gx1 = std::min(f_.nx - 1, gx0 + kG * kB - 1);
        const int gnx = std::clamp(ci, gx0, gx1);
        if (std::abs(gnx - ci) > rc_ ||
            !(gmax_[size_t(g) + size_t(gx_) * size_t(bj)] - h(gnx - ci, ny - cj) > best)) {
          bi = (g + 1) * kG - 1;
          continue;
        }
      }
      const int x0 = bi * kB, x1 = std::min(f_.nx - 1, x0 + kB - 1);
      const int nx = std::clamp(ci, x0, x1);
      if (std::abs(nx - ci) > rc_ || std::abs(ny - cj) > rc_) continue;
      const float hn = h(nx - ci, ny - cj);  // smallest cutter height over the block
      const float top = bmax_[size_t(bi) + size_t(bx_) * size_t(bj)];
      if (!(top - hn > best)) continue;
      // 8 lanes per row: the padded stencil is +inf outside the radius, the padded field kNone
      // beyond its edge, so no row needs clipping; one horizontal max per block.
      // GCC's vector extension: one 8-lane register (AVX2) or two SSE halves; the lane max
      // `l < d ? d : l` is std::max's, lane by lane (the scalar loop was not vectorized).
      static_assert(kB == 8, "the lane vector holds one block row");
      typedef float V8 __attribute__((vector_size(32)));
      V8 lane;
      for (int k = 0; k < kB; ++k) lane[k] = kNone;
      const int ja = std::max(y0, j0), jb = std::min(y1, j1);
      for (int j = ja; j <= jb; ++j) {
        const float* z = &zpad_[size_t(pitch_) * size_t(j) + size_t(x0)];
        const float* hr = &hpad_[size_t(x0 - ci + rc_ + kB) + size_t(hw_) * size_t(j - cj + rc_)];
        V8 zv, hv;
        std::memcpy(&zv, z, sizeof zv);
        std::memcpy(&hv, hr, sizeof hv);
        const V8 d = zv - hv;
        lane = lane < d ? d : lane;
      }
      float m = lane[0];
      for (int k = 1; k < kB; ++k) m = std::max(m, lane[k]);
      if (m > best) {
        best = m;
        for (int j = ja; j <= jb; ++j) {
          const float* z = &zpad_[size_t(pitch_) * size_t(j) + size_t(x0)];
          const float* hr = &hpad_[size_t(x0 - ci + rc_ + kB) + size_t(hw_) * size_t(j - cj + rc_)];
          for (int k = 0; k < kB; ++k)
            if (z[k] - hr[k] == m) {
              bestI = x0 + k;
              bestJ = j;
            }
        }
      }
    }
  }
  hi = bestI;
  hj = bestJ;
  return best;
}

}  // namespace voxcam::relief
