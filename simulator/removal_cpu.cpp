// CPU backend of material removal: OpenMP over the bricks a batch of primitives touches.
//
// Per batch: (1) in parallel over primitives, every brick in the primitive's reach that holds
// material is tested at its centre (the swept distance is 1-Lipschitz, so one value decides
// whether any voxel can change, or whether the whole brick is inside the tool); (2) the
// (brick, primitive) pairs are sorted by brick then primitive, and uniform-inside bricks that
// will be cut are allocated (serially, recycling freed pool slots); (3) in parallel over bricks,
// each brick applies its primitives in program order, so bytes and attribution equal a
// sequential replay and do not depend on the thread count; (4) bricks that became empty are freed.
// Untouched bricks cost nothing; bricks fully inside the tool are cleared without a voxel loop, and
// inside a brick 4³ sub-blocks are tested the same way before their voxels are.
#include <algorithm>
#include <cmath>

#include "simulator/removal.h"

#if defined(VOXCAM_HAVE_OPENMP)
#include <omp.h>
#endif

namespace voxcam::simulator {

namespace {

using namespace detail;

constexpr int kS = kB / 2;  // sub-block edge (voxels)

struct PairOut {
  uint32_t flags = 0;
  float at[3] = {0, 0, 0};
};

class CpuRemoval final : public RemovalBackend {
 public:
  CpuRemoval(Stock& stock, std::vector<ToolShape> tools)
      : stock_(stock), tools_(std::move(tools)) {
    const Aabb mb = stock.materialBounds().empty()
                        ? Aabb{stock.spec().origin,
                               stock.spec().origin +
                                   stock.spec().voxel * (stock.spec().dims.cast<double>() -
                                                         Vec3d::Ones())}
                        : stock.materialBounds();
    for (int a = 0; a < 3; ++a) {
      mlo_[a] = mb.min[a];
      mhi_[a] = mb.max[a];
    }
    mr_ = stock.materialRadius();
    // Bricks allocated while cutting should not move the pools (a copied Stock has no spare
    // capacity): reserve once here.
    if (stock.poolMut().capacity() < stock.pool().size() + stock.pool().size() / 2)
      stock.reservePool(2 * (stock.pool().size() / kBV) + 1024);
  }

  Backend backend() const override { return Backend::Cpu; }
  void sync() override {}

  void apply(const CutPrimitive* prims, size_t n, PrimResult* results) override {
    for (size_t i = 0; i < n; ++i) results[i] = PrimResult{0, {0, 0, 0}};
    if (n == 0) return;
    const double v = stock_.spec().voxel;
    const double w = stock_.spec().rampHalfWidth();
    const double hd = 0.5 * std::sqrt(3.0) * (kB - 1) * v;
    const double tolB = brickTolerance(v), tolV = voxelTolerance(v);
    const double lo = -(hd + w), hi = hd + w + tolB;
    const double hd4 = 0.5 * std::sqrt(3.0) * (kS - 1) * v;
    const double lo4 = -(hd4 + w), hi4 = hd4 + w + tolB;

    // (1) candidate pairs, key = brick << 32 | prim << 1 | full
    StockView g = stock_.mutableView();
    int nt = 1;
#if defined(VOXCAM_HAVE_OPENMP)
    nt = omp_get_max_threads();
#endif
    std::vector<std::vector<uint64_t>> per(static_cast<size_t>(nt));
#pragma omp parallel num_threads(nt)
    {
      int me = 0;
#if defined(VOXCAM_HAVE_OPENMP)
      me = omp_get_thread_num();
#endif
      std::vector<uint64_t>& mine = per[size_t(me)];
#pragma omp for schedule(dynamic, 8)
      for (int64_t p = 0; p < int64_t(n); ++p) {
        const CutPrimitive& c = prims[p];
        const ToolShape& s = tools_[c.tool];
        const BrickRange r = primBricks(g, s, c, mlo_, mhi_, mr_);
        if (r.empty()) continue;
        const double ca = c.ca, sa = c.sa;
        for (int bk = r.k0; bk <= r.k1; ++bk)
          for (int bj = r.j0; bj <= r.j1; ++bj)
            for (int bi = r.i0; bi <= r.i1; ++bi) {
              const int b = bi + g.bx * (bj + g.by * bk);
              if (g.table[b] == kTagOutside) continue;
              const double x = g.ox + v * (bi * kB + 0.5 * (kB - 1));
              const double y = g.oy + v * (bj * kB + 0.5 * (kB - 1));
              const double z = g.oz + v * (bk * kB + 0.5 * (kB - 1));
              double dc, dsh;
              const double d = sweptDistance(s, c, ca, sa, x, y, z, lo, hi, tolB, &dc, &dsh);
              if (d >= hi) continue;
              const uint64_t full = d <= lo ? 1 : 0;
              mine.push_back((uint64_t(b) << 32) | (uint64_t(p) << 1) | full);
            }
      }
    }
    keys_.clear();
    for (auto& m : per) keys_.insert(keys_.end(), m.begin(), m.end());
    if (keys_.empty()) return;
    std::sort(keys_.begin(), keys_.end());

    // (2) group by brick; allocate uniform-inside bricks whose first pair is not a full cut.
    groups_.clear();
    for (size_t i = 0; i < keys_.size();) {
      size_t j = i;
      const uint32_t b = uint32_t(keys_[i] >> 32);
      while (j < keys_.size() && uint32_t(keys_[j] >> 32) == b) ++j;
      groups_.push_back({i, j});
      i = j;
    }
    std::vector<uint32_t>& table = stock_.tableMut();
    for (const auto& [i0, i1] : groups_) {
      const int b = int(keys_[i0] >> 32);
      if (table[size_t(b)] != kTagInside) continue;
      if (keys_[i0] & 1) {
        // Fully inside the tool at its first cut: the material there goes at once.
        const uint32_t p = uint32_t((keys_[i0] >> 1) & 0x7fffffffu);
        table[size_t(b)] = kTagOutside;
        flagBrickCentre(g, b, prims[p], results[p]);
        continue;
      }
      stock_.allocateBrick(b, 255);
    }
    g = stock_.mutableView();  // the pool may have moved

    // (3) per brick, its primitives in program order. Findings are rare: flagged pairs are
    // collected per thread and ordered afterwards.
    std::vector<uint8_t> emptied(groups_.size(), 0);
    std::vector<std::vector<std::pair<size_t, PairOut>>> flagged(static_cast<size_t>(nt));
#pragma omp parallel for schedule(dynamic, 4) num_threads(nt)
    for (int64_t gi = 0; gi < int64_t(groups_.size()); ++gi) {
      int me = 0;
#if defined(VOXCAM_HAVE_OPENMP)
      me = omp_get_thread_num();
#endif
      const auto [i0, i1] = groups_[size_t(gi)];
      const int b = int(keys_[i0] >> 32);
      const uint32_t t = g.table[b];
      if (t < 2) continue;
      const uint32_t slot = t - 2;
      const int bi = b % g.bx, bj = (b / g.bx) % g.by, bk = b / (g.bx * g.by);
      for (size_t q = i0; q < i1; ++q) {
        const uint32_t p = uint32_t((keys_[q] >> 1) & 0x7fffffffu);
        const CutPrimitive& c = prims[p];
        const ToolShape& s = tools_[c.tool];
        PairOut out;
        struct Flush {
          std::vector<std::pair<size_t, PairOut>>& to;
          size_t q;
          PairOut& out;
          ~Flush() {
            if (out.flags) to.emplace_back(q, out);
          }
        } flush{flagged[size_t(me)], q, out};
        if (keys_[q] & 1) {
          uint8_t* vox = g.pool + size_t(slot) * kBV;
          bool any = false;
          for (int l = 0; l < kBV; ++l) any = any || vox[l] >= kFindingBytes;
          if (any) {
            out.flags |= kFlagChanged;
            const double x = g.ox + v * (bi * kB + 0.5 * (kB - 1));
            const double y = g.oy + v * (bj * kB + 0.5 * (kB - 1));
            const double z = g.oz + v * (bk * kB + 0.5 * (kB - 1));
            out.at[0] = float(x);
            out.at[1] = float(y);
            out.at[2] = float(z);
            double dc, dsh;
            sweptDistance(s, c, c.ca, c.sa, x, y, z, lo, hi, tolB, &dc, &dsh);
            if (dsh <= lo && dsh < dc) out.flags |= kFlagShank;
          }
          std::fill_n(vox, kBV, uint8_t(0));
          emptied[size_t(gi)] = 1;
          break;  // nothing left for later primitives
        }
        const double ca = c.ca, sa = c.sa;
        // Sub-blocks of 4³ voxels first: one swept distance at the centre decides "no voxel
        // changes" or "all go to 0" exactly as the voxel loop would (the distance is 1-Lipschitz).
        uint8_t* vox = g.pool + size_t(slot) * kBV;
        uint32_t* mv = g.moves + size_t(slot) * kBV;
        for (int sb = 0; sb < 8; ++sb) {
          const int si = (sb & 1) * kS, sj = ((sb >> 1) & 1) * kS, sk = ((sb >> 2) & 1) * kS;
          bool any = false;
          for (int lk = sk; lk < sk + kS && !any; ++lk)
            for (int lj = sj; lj < sj + kS && !any; ++lj)
              for (int li = si; li < si + kS; ++li)
                if (vox[li + kB * (lj + kB * lk)]) {
                  any = true;
                  break;
                }
          if (!any) continue;
          const double x = g.ox + v * (bi * kB + si + 0.5 * (kS - 1));
          const double y = g.oy + v * (bj * kB + sj + 0.5 * (kS - 1));
          const double z = g.oz + v * (bk * kB + sk + 0.5 * (kS - 1));
          double dc, dsh;
          const double d = sweptDistance(s, c, ca, sa, x, y, z, lo4, hi4, tolB, &dc, &dsh);
          if (d >= hi4) continue;
          if (d <= lo4) {
            bool hit = false;
            for (int lk = sk; lk < sk + kS; ++lk)
              for (int lj = sj; lj < sj + kS; ++lj)
                for (int li = si; li < si + kS; ++li) {
                  if (bi * kB + li >= g.nx || bj * kB + lj >= g.ny || bk * kB + lk >= g.nz)
                    continue;
                  const int idx = li + kB * (lj + kB * lk);
                  if (!vox[idx]) continue;
                  hit = hit || vox[idx] >= kFindingBytes;
                  vox[idx] = 0;
                  mv[idx] = c.move;
                }
            if (hit) {
              if (!(out.flags & kFlagChanged)) {
                out.at[0] = float(x);
                out.at[1] = float(y);
                out.at[2] = float(z);
              }
              out.flags |= kFlagChanged;
              if (dsh <= lo4 && dsh < dc) out.flags |= kFlagShank;
            }
            continue;
          }
          for (int lk = sk; lk < sk + kS; ++lk)
            for (int lj = sj; lj < sj + kS; ++lj)
              for (int li = si; li < si + kS; ++li) {
                float at[3];
                const uint32_t f = cutBrickVoxel(g, s, c, ca, sa, slot, li, lj, lk, bi * kB,
                                                 bj * kB, bk * kB, tolV, at);
                if (f && !(out.flags & kFlagChanged)) {
                  out.at[0] = at[0];
                  out.at[1] = at[1];
                  out.at[2] = at[2];
                }
                out.flags |= f;
              }
        }
      }
    }

    // (4) reduce findings in (brick, primitive) order; free emptied bricks.
    std::vector<std::pair<size_t, PairOut>> all;
    for (auto& f : flagged) all.insert(all.end(), f.begin(), f.end());
    std::sort(all.begin(), all.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    for (const auto& [q, out] : all) {
      const uint32_t p = uint32_t((keys_[q] >> 1) & 0x7fffffffu);
      if (!(results[p].flags & kFlagChanged)) {
        for (int a = 0; a < 3; ++a) results[p].at[a] = out.at[a];
      }
      results[p].flags |= out.flags;
    }
    for (size_t gi = 0; gi < groups_.size(); ++gi)
      if (emptied[gi]) stock_.freeBrick(int(keys_[groups_[gi].first] >> 32), kTagOutside);
  }

 private:
  // A uniform-inside brick wholly inside the tool: a finding at its centre.
  void flagBrickCentre(const StockView& g, int b, const CutPrimitive& c, PrimResult& r) {
    const double v = g.voxel, w = g.w;
    const double hd = 0.5 * std::sqrt(3.0) * (kB - 1) * v;
    const int bi = b % g.bx, bj = (b / g.bx) % g.by, bk = b / (g.bx * g.by);
    const double x = g.ox + v * (bi * kB + 0.5 * (kB - 1));
    const double y = g.oy + v * (bj * kB + 0.5 * (kB - 1));
    const double z = g.oz + v * (bk * kB + 0.5 * (kB - 1));
    double dc, dsh;
    const double lo = -(hd + w), hi = hd + w;
    sweptDistance(tools_[c.tool], c, c.ca, c.sa, x, y, z, lo, hi,
                  brickTolerance(v), &dc, &dsh);
    if (!(r.flags & kFlagChanged)) {
      r.at[0] = float(x);
      r.at[1] = float(y);
      r.at[2] = float(z);
    }
    r.flags |= kFlagChanged;
    if (dsh <= lo && dsh < dc) r.flags |= kFlagShank;
  }

  Stock& stock_;
  std::vector<ToolShape> tools_;
  double mlo_[3], mhi_[3], mr_;
  std::vector<uint64_t> keys_;
  std::vector<std::pair<size_t, size_t>> groups_;
};

}  // namespace

std::unique_ptr<RemovalBackend> makeCpuRemoval(Stock& stock, std::vector<ToolShape> tools) {
  return std::make_unique<CpuRemoval>(stock, std::move(tools));
}

}  // namespace voxcam::simulator
