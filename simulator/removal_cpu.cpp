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
#include <cstdlib>
#include <cstring>
#include <limits>
#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "core/progress.h"
#include "simulator/collision.h"
#include "simulator/removal.h"

#if defined(VOXCAM_HAVE_OPENMP)
#include <omp.h>
#endif

namespace voxcam::simulator {

namespace {

using namespace detail;

constexpr int kS = kB / 2;  // sub-block edge (voxels)
constexpr int kSV = kS * kS * kS;

// The voxel loop's fast path for ball ends (ToolShape::ball): below the lowest ball centre (and
// out of the shank's reach) the swept distance of removal_impl.h is the capsule around the centre
// segment, for ball == 1 and ball == 2 alike. This evaluates it for the 64 voxels of one 4³
// sub-block without the general function's branches and rejections (which only ever return
// bytes of 255 where the capsule gives 255 too), four voxels at a time with AVX2 where the CPU has it.
struct BallArgs {
  double ox, oy, oz, voxel;  // grid
  int i0, j0, k0;            // first voxel of the sub-block
  double ca, sa;             // the primitive's frame
  double p0x, p0y, p0z, dx, dy, dz, vv, zlow;
  double R, lo, hi, w;
  int ball;                  // 1 or 2 (ToolShape::ball)
  double shankBottom;        // 1e300: no shank
};

// One row of 4 voxels (li = 0..3 at fixed y, z): whether it needs the general path (above the
// lowest centre, or within reach of the shank), from its tool-frame height qz.
inline bool ballRowBad(const BallArgs& a, double qz) {
  const double rz = qz - a.R;
  // ball 2: the capsule branch needs rz <= min(0, dz); ball 1: its flank is skipped when
  // qz - zlow - R <= -hi. The shank piece is skipped when qz - zlow - shankBottom <= -hi.
  const bool capsule = a.ball == 2 ? rz <= a.zlow : qz - a.zlow - a.R <= -a.hi;
  return !capsule || qz - a.zlow - a.shankBottom > -a.hi;
}

// The fast path's result for one sub-block: the voxels (bit l = li + 4·(lj + 4·lk)) whose byte
// may go down, with their exact new byte in nv[l]; the caller keeps those with nv < old.
struct BallOut {
  uint64_t mask = 0;
  uint8_t nv[kSV];
};

// Scalar version: every voxel, exactly as sweptDistance and encodeCut compute it. `vox` is the
// brick's bytes, (si, sj, sk) the sub-block's first voxel in the brick. False: a voxel needs the
// general path (nothing is written).
bool ballSubBlockScalar(const BallArgs& a, const uint8_t*, int, int, int, BallOut& out) {
  for (int r = 0; r < kS * kS; ++r) {
    const int lj = r & 3, lk = r >> 2;
    const double y = a.oy + a.voxel * double(a.j0 + lj);
    const double z = a.oz + a.voxel * double(a.k0 + lk);
    const double py = a.ca * y + a.sa * z, pz = -a.sa * y + a.ca * z;
    const double qy = py - a.p0y, qz = pz - a.p0z, rz = qz - a.R;
    if (ballRowBad(a, qz)) return false;
    for (int li = 0; li < kS; ++li) {
      const double qx = (a.ox + a.voxel * double(a.i0 + li)) - a.p0x;
      double t = (qx * a.dx + qy * a.dy + rz * a.dz) / a.vv;
      t = dclamp(t, 0.0, 1.0);
      const double ex = qx - t * a.dx, ey = qy - t * a.dy, ez = rz - t * a.dz;
      const double d = dclamp(sqrt(ex * ex + ey * ey + ez * ez) - a.R, a.lo, a.hi);
      out.nv[li + kS * r] = encodeCut(d, a.w);
    }
  }
  out.mask = ~uint64_t(0);
  return true;
}

#if defined(__x86_64__)
// AVX2, a row of 4 voxels per vector, in two steps:
//   (1) a conservative test without division or square root: a voxel's byte can only go down
//       when d < T(old) = w·(old − 128.5)/128 (encodeCut is monotone; d ≥ −R always), i.e. when
//       |p − segment|² < (R + T + ε)²; the closest point's parameter from a reciprocal is off by
//       ulps, which moves |p − segment|² by far less than ε (10⁻⁶ voxel) does;
//   (2) rows with a candidate get the exact bytes: min/max_pd(a, b) are exactly a < b ? a : b and
//       a > b ? a : b (dmin, dmax), floor_pd is floor, div_pd/sqrt_pd are correctly rounded and
//       there is no FMA, so every lane rounds as the scalar code does: the bytes are identical.
__attribute__((target("avx2"))) bool ballSubBlockAvx2(const BallArgs& a, const uint8_t* vox,
                                                      int si, int sj, int sk, BallOut& out) {
  const __m256d dx = _mm256_set1_pd(a.dx), dy = _mm256_set1_pd(a.dy), dz = _mm256_set1_pd(a.dz);
  const __m256d vv = _mm256_set1_pd(a.vv), R = _mm256_set1_pd(a.R);
  const __m256d lo = _mm256_set1_pd(a.lo), hi = _mm256_set1_pd(a.hi), w = _mm256_set1_pd(a.w);
  const __m256d zero = _mm256_setzero_pd(), one = _mm256_set1_pd(1.0);
  const __m256d c128 = _mm256_set1_pd(128.0), half = _mm256_set1_pd(0.5);
  const __m256d c255 = _mm256_set1_pd(255.0);
  const __m256d inv = _mm256_set1_pd(1.0 / a.vv);
  // R + T(old) + ε = old·(w/128) + (R − 128.5·w/128 + ε)
  const __m256d tk = _mm256_set1_pd(a.w / 128.0);
  const __m256d t0 = _mm256_set1_pd(a.R - 128.5 * a.w / 128.0 + 1e-6 * a.voxel);
  double xs[kS];
  for (int li = 0; li < kS; ++li) xs[li] = (a.ox + a.voxel * double(a.i0 + li)) - a.p0x;
  const __m256d qx = _mm256_loadu_pd(xs);
  const __m256d qxdx = _mm256_mul_pd(qx, dx);
  uint64_t mask = 0;
  for (int r = 0; r < kS * kS; ++r) {
    const int lj = r & 3, lk = r >> 2;
    uint32_t old4;
    std::memcpy(&old4, vox + si + kB * (sj + lj + kB * (sk + lk)), 4);
    if (!old4) continue;  // all air already
    const double y = a.oy + a.voxel * double(a.j0 + lj);
    const double z = a.oz + a.voxel * double(a.k0 + lk);
    const double py = a.ca * y + a.sa * z, pz = -a.sa * y + a.ca * z;
    const double qy = py - a.p0y, qz = pz - a.p0z, rz = qz - a.R;
    if (ballRowBad(a, qz)) return false;
    const __m256d vqy = _mm256_set1_pd(qy), vrz = _mm256_set1_pd(rz);
    const __m256d tq = _mm256_add_pd(_mm256_add_pd(qxdx, _mm256_set1_pd(qy * a.dy)),
                                     _mm256_set1_pd(rz * a.dz));
    // (1) the test
    {
      __m256d t = _mm256_min_pd(_mm256_max_pd(_mm256_mul_pd(tq, inv), zero), one);
      const __m256d ex = _mm256_sub_pd(qx, _mm256_mul_pd(t, dx));
      const __m256d ey = _mm256_sub_pd(vqy, _mm256_mul_pd(t, dy));
      const __m256d ez = _mm256_sub_pd(vrz, _mm256_mul_pd(t, dz));
      const __m256d s2 = _mm256_add_pd(
          _mm256_add_pd(_mm256_mul_pd(ex, ex), _mm256_mul_pd(ey, ey)), _mm256_mul_pd(ez, ez));
      const __m256d o = _mm256_cvtepi32_pd(_mm_cvtepu8_epi32(_mm_cvtsi32_si128(int(old4))));
      __m256d th = _mm256_add_pd(_mm256_mul_pd(o, tk), t0);
      th = _mm256_max_pd(th, zero);
      const int m = _mm256_movemask_pd(_mm256_cmp_pd(s2, _mm256_mul_pd(th, th), _CMP_LT_OQ));
      if (!m) continue;
      mask |= uint64_t(m) << (kS * r);
    }
    // (2) the exact bytes of the row
    __m256d t = _mm256_div_pd(tq, vv);
    t = _mm256_min_pd(_mm256_max_pd(t, zero), one);
    const __m256d ex = _mm256_sub_pd(qx, _mm256_mul_pd(t, dx));
    const __m256d ey = _mm256_sub_pd(vqy, _mm256_mul_pd(t, dy));
    const __m256d ez = _mm256_sub_pd(vrz, _mm256_mul_pd(t, dz));
    const __m256d s2 = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(ex, ex), _mm256_mul_pd(ey, ey)),
                                     _mm256_mul_pd(ez, ez));
    __m256d d = _mm256_sub_pd(_mm256_sqrt_pd(s2), R);
    d = _mm256_min_pd(_mm256_max_pd(d, lo), hi);
    __m256d e = _mm256_add_pd(c128, _mm256_div_pd(_mm256_mul_pd(c128, d), w));
    e = _mm256_floor_pd(_mm256_add_pd(e, half));
    e = _mm256_min_pd(_mm256_max_pd(e, zero), c255);
    alignas(16) int32_t iv[kS];
    _mm_store_si128(reinterpret_cast<__m128i*>(iv), _mm256_cvttpd_epi32(e));
    for (int li = 0; li < kS; ++li) out.nv[li + kS * r] = uint8_t(iv[li]);
  }
  out.mask = mask;
  return true;
}
#endif

bool ballSubBlock(const BallArgs& a, const uint8_t* vox, int si, int sj, int sk, BallOut& out) {
#if defined(__x86_64__)
  static const bool avx2 = __builtin_cpu_supports("avx2") && !std::getenv("VOXCAM_NO_AVX2");
  if (avx2) return ballSubBlockAvx2(a, vox, si, sj, sk, out);
#endif
  return ballSubBlockScalar(a, vox, si, sj, sk, out);
}

// Sorts one thread's pair keys (brick << 32 | prim << 1 | full). The thread produced them in
// ascending primitive order (dynamic schedule: its chunks come in order), so a stable LSD radix
// sort on the brick bits alone gives ascending keys: two passes of 11 bits over the keys instead
// of a comparison sort (std::sort was 6 % of the CPU time of the finishing bench). Falls back to
// std::sort if the order assumption ever fails.
void sortKeysByBrick(std::vector<uint64_t>& keys, std::vector<uint64_t>& tmp, int brickBits) {
  const size_t n = keys.size();
  if (n < 2) return;
  const auto prim = [](uint64_t k) { return uint32_t(k >> 1) & 0x7fffffffu; };
  for (size_t i = 1; i < n; ++i)
    if (prim(keys[i]) < prim(keys[i - 1])) {
      std::sort(keys.begin(), keys.end());
      return;
    }
  constexpr int kBits = 11;
  constexpr uint32_t kMask = (1u << kBits) - 1;
  tmp.resize(n);
  for (int shift = 0; shift < brickBits; shift += kBits) {
    uint32_t count[kMask + 1] = {};
    for (const uint64_t k : keys) ++count[(k >> (32 + shift)) & kMask];
    uint32_t sum = 0;
    for (uint32_t& c : count) {
      const uint32_t here = c;
      c = sum;
      sum += here;
    }
    for (const uint64_t k : keys) tmp[count[(k >> (32 + shift)) & kMask]++] = k;
    keys.swap(tmp);
  }
}

struct PairOut {
  uint32_t flags = 0;
  float at[3] = {0, 0, 0};
};

// One (brick, primitive) pair's engagement (removal_impl.h EngageView), gathered locally and
// added to the move's record once when the pair is done: a one-bin move's mass in `acc`, a longer
// move's in a window of bins (allocated on first use), the lateral span in slo/shi.
struct PairEng {
  static constexpr int kW = 64;
  const EngageView* e;
  uint32_t move, first = 0, nb = 0;
  unsigned long long acc = 0;
  long base = -1;
  int slo = std::numeric_limits<int>::max(), shi = std::numeric_limits<int>::min();
  unsigned long long wm[kW];
  int wlo[kW], whi[kW];
  PairEng(const EngageView* view, uint32_t m) : e(view), move(m) {
    if (e) {
      first = e->binStart[m];
      nb = e->binStart[m + 1] - first;
    }
  }
  PairEng(const PairEng&) = delete;
  PairEng& operator=(const PairEng&) = delete;
  // The window slot of `bin`, -1 outside (then the caller's atomics go straight to the record).
  int slot(uint32_t bin) {
    if (base < 0) {
      base = std::max(0L, long(bin) - kW / 2);
      for (int w = 0; w < kW; ++w) {
        wm[w] = 0;
        wlo[w] = std::numeric_limits<int>::max();
        whi[w] = std::numeric_limits<int>::min();
      }
    }
    const long w = long(bin) - base;
    return w >= 0 && w < kW ? int(w) : -1;
  }
  void add(uint32_t bin, unsigned long long dm) {
    const int w = slot(bin);
    if (w >= 0)
      wm[w] += dm;
    else
      __atomic_fetch_add(&e->mass[first + bin], dm, __ATOMIC_RELAXED);
  }
  void cross(uint32_t bin, int hq, int sq) {
    slo = std::min(slo, sq);
    shi = std::max(shi, sq);
    const int w = slot(bin);
    if (w >= 0) {
      wlo[w] = std::min(wlo[w], hq);
      whi[w] = std::max(whi[w], hq);
    } else {
      atomicMinInt(&e->hlo[first + bin], hq);
      atomicMaxInt(&e->hhi[first + bin], hq);
    }
  }
  static void atomicMinInt(int* p, int v) {
    int cur = __atomic_load_n(p, __ATOMIC_RELAXED);
    while (v < cur &&
           !__atomic_compare_exchange_n(p, &cur, v, true, __ATOMIC_RELAXED, __ATOMIC_RELAXED)) {
    }
  }
  static void atomicMaxInt(int* p, int v) {
    int cur = __atomic_load_n(p, __ATOMIC_RELAXED);
    while (v > cur &&
           !__atomic_compare_exchange_n(p, &cur, v, true, __ATOMIC_RELAXED, __ATOMIC_RELAXED)) {
    }
  }
  ~PairEng() {
    if (!e || nb == 0) return;
    if (acc) __atomic_fetch_add(&e->mass[first], acc, __ATOMIC_RELAXED);
    if (base >= 0)
      for (int w = 0; w < kW && size_t(base) + size_t(w) < nb; ++w) {
        const size_t b = first + size_t(base) + size_t(w);
        if (wm[w]) __atomic_fetch_add(&e->mass[b], wm[w], __ATOMIC_RELAXED);
        if (whi[w] >= wlo[w]) {
          atomicMinInt(&e->hlo[b], wlo[w]);
          atomicMaxInt(&e->hhi[b], whi[w]);
        }
      }
    if (shi >= slo) {
      atomicMinInt(&e->slo[move], slo);
      atomicMaxInt(&e->shi[move], shi);
    }
  }
};

class CpuRemoval final : public RemovalBackend {
 public:
  CpuRemoval(Stock& stock, std::vector<ToolShape> tools, uint32_t rotaryAxis)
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
    mr_ = stock.materialRadius(rotaryAxis);
    // Bricks allocated while cutting should not move the pools (a copied Stock has no spare
    // capacity): reserve once here.
    if (stock.poolMut().capacity() < stock.pool().size() + stock.pool().size() / 2)
      stock.reservePool(2 * (stock.pool().size() / kBV) + 1024);
  }

  Backend backend() const override { return Backend::Cpu; }
  void sync() override {}
  void syncAndCompact() override { stock_.compact(); }
  size_t preferredBatch() const override { return 8192; }
  bool setEngagement(const EngageView* view) override {
    eng_ = view;
    return true;
  }
  void check(const CutPrimitive* prims, size_t n, const CheckShape* shapes, size_t, double horizon,
             CheckResult* out) override {
    checkCpu(stock_.mutableView(), mlo_, mhi_, mr_, shapes, tools_.data(), prims, n, horizon, out);
  }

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
    // Per-thread key lists kept across batches (no reallocation and page faults per batch).
    if (per_.size() < size_t(nt)) {
      per_.resize(size_t(nt));
      perTmp_.resize(size_t(nt));
    }
    std::vector<std::vector<uint64_t>>& per = per_;
    for (auto& m : per) m.clear();
#pragma omp parallel num_threads(nt)
    {
      int me = 0;
#if defined(VOXCAM_HAVE_OPENMP)
      me = omp_get_thread_num();
#endif
      std::vector<uint64_t>& mine = per[size_t(me)];
#pragma omp for schedule(dynamic, 8)
      for (int64_t p = 0; p < int64_t(n); ++p) {
        if (cancelRequested()) continue;  // Ctrl-C: the batch is abandoned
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
    // Sort each thread's keys in parallel, then merge (the keys are distinct).
    int brickBits = 1;
    while (brickBits < 32 && (uint64_t(1) << brickBits) < uint64_t(g.bx) * g.by * g.bz) ++brickBits;
#pragma omp parallel for schedule(static, 1) num_threads(nt)
    for (int t = 0; t < nt; ++t) sortKeysByBrick(per[size_t(t)], perTmp_[size_t(t)], brickBits);
    keys_.clear();
    for (auto& m : per) {
      const size_t mid = keys_.size();
      keys_.insert(keys_.end(), m.begin(), m.end());
      std::inplace_merge(keys_.begin(), keys_.begin() + std::ptrdiff_t(mid), keys_.end());
    }
    if (keys_.empty()) return;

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
        if (eng_) {
          PairEng pe(eng_, prims[p].move);
          engageBrickCleared(g, b, nullptr, prims[p], pe);
        }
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
      // Ctrl-C: skip the rest of the batch (Simulation::flush throws CancelledError after it).
      if (cancelRequested()) continue;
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
        // Engagement of a one-bin move: summed here, one atomic add per pair.
        PairEng massFlush(eng_, c.move);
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
          if (eng_) engageBrickCleared(g, b, vox, c, massFlush);
          std::fill_n(vox, kBV, uint8_t(0));
          emptied[size_t(gi)] = 1;
          break;  // nothing left for later primitives
        }
        const double ca = c.ca, sa = c.sa;
        BallArgs ba;
        const bool ballOk = s.ball != 0 && setBallArgs(g, s, c, ba);
        // Sub-blocks of 4³ voxels first: one swept distance at the centre decides "no voxel
        // changes" or "all go to 0" exactly as the voxel loop would (the distance is 1-Lipschitz).
        uint8_t* vox = g.pool + size_t(slot) * kBV;
        uint32_t* mv = g.moves + size_t(slot) * kBV;
        for (int sb = 0; sb < 8; ++sb) {
          const int si = (sb & 1) * kS, sj = ((sb >> 1) & 1) * kS, sk = ((sb >> 2) & 1) * kS;
          uint32_t any = 0;  // a row of 4 voxels at a time
          for (int lk = sk; lk < sk + kS; ++lk)
            for (int lj = sj; lj < sj + kS; ++lj) {
              uint32_t row;
              std::memcpy(&row, vox + si + kB * (lj + kB * lk), 4);
              any |= row;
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
            if (eng_) engageCleared(g, c, bi * kB, bj * kB, bk * kB, vox, si, sj, sk, massFlush);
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
          if (ballOk) {
            ba.i0 = bi * kB + si;
            ba.j0 = bj * kB + sj;
            ba.k0 = bk * kB + sk;
            BallOut bo;
            if (ba.i0 + kS <= g.nx && ba.j0 + kS <= g.ny && ba.k0 + kS <= g.nz &&
                ballSubBlock(ba, vox, si, sj, sk, bo)) {
              for (uint64_t m = bo.mask; m; m &= m - 1) {
                const int l = __builtin_ctzll(m);
                const int li = si + (l & 3), lj = sj + ((l >> 2) & 3), lk = sk + (l >> 4);
                const int idx = li + kB * (lj + kB * lk);
                const uint8_t old = vox[idx], nv = bo.nv[l];
                if (nv >= old) continue;  // also old == 0
                vox[idx] = nv;
                mv[idx] = c.move;
                if (eng_)
                  engage(c, g.ox + v * (bi * kB + li), g.oy + v * (bj * kB + lj),
                         g.oz + v * (bk * kB + lk), old, nv, massFlush);
                if (int(old) - int(nv) >= kFindingBytes && !(out.flags & kFlagChanged)) {
                  out.flags |= kFlagChanged;
                  out.at[0] = float(g.ox + g.voxel * (bi * kB + li));
                  out.at[1] = float(g.oy + g.voxel * (bj * kB + lj));
                  out.at[2] = float(g.oz + g.voxel * (bk * kB + lk));
                }
              }
              continue;
            }
          }
          for (int lk = sk; lk < sk + kS; ++lk)
            for (int lj = sj; lj < sj + kS; ++lj)
              for (int li = si; li < si + kS; ++li) {
                float at[3];
                const int idx = li + kB * (lj + kB * lk);
                const uint8_t old = vox[idx];
                const uint32_t f = cutBrickVoxel(g, s, c, ca, sa, slot, li, lj, lk, bi * kB,
                                                 bj * kB, bk * kB, tolV, at);
                if (eng_ && vox[idx] != old)
                  engage(c, g.ox + v * (bi * kB + li), g.oy + v * (bj * kB + lj),
                         g.oz + v * (bk * kB + lk), old, vox[idx], massFlush);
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
  // The per-primitive part of BallArgs; false for a primitive of zero length or one turned about
  // Y (the fast path rotates rows of 4 voxels along X about X only): the general path.
  static bool setBallArgs(const StockView& g, const ToolShape& s, const CutPrimitive& c,
                          BallArgs& a) {
    if (c.axis != 0 && !(c.ca == 1 && c.sa == 0)) return false;
    a.ox = g.ox;
    a.oy = g.oy;
    a.oz = g.oz;
    a.voxel = g.voxel;
    a.ca = c.ca;
    a.sa = c.sa;
    a.p0x = c.p0[0];
    a.p0y = c.p0[1];
    a.p0z = c.p0[2];
    a.dx = c.p1[0] - c.p0[0];
    a.dy = c.p1[1] - c.p0[1];
    a.dz = c.p1[2] - c.p0[2];
    a.vv = a.dx * a.dx + a.dy * a.dy + a.dz * a.dz;
    a.zlow = dmin(0.0, a.dz);
    a.R = s.r2;
    a.w = g.w;
    a.lo = -g.w;
    a.hi = g.w;
    a.ball = s.ball;
    a.shankBottom = shankOrNeckBottom(s);
    return a.vv > 0;
  }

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

  // One voxel of primitive c lowered from `old` to `nv` (engagement recording on).
  // A one-bin move's mass goes to `acc` (added once per pair by the caller): the common case of
  // short finishing moves costs an add, no search for the bin.
  void engage(const CutPrimitive& c, double x, double y, double z, uint8_t old, uint8_t nv,
              PairEng& pe) const {
    if (pe.nb == 0) return;
    const uint32_t dm = eng_->massOf[old] - eng_->massOf[nv];
    const bool crossed = old >= 128 && nv < 128;  // the centre went from material to air
    if (pe.nb == 1) {
      pe.acc += dm;
      if (!crossed) return;
    }
    uint32_t bin;
    double h, lat;
    engageLocate(tools_[c.tool], c, x, y, z, pe.nb, &bin, &h, &lat);
    if (pe.nb > 1 && dm) pe.add(bin, dm);
    if (!crossed) return;
    const double inv = 8.0 / stock_.spec().voxel;
    pe.cross(bin, int(std::floor(h * inv)), int(std::floor(lat * inv)));
  }
  static void atomicMin(int* p, int v) {
    int cur = __atomic_load_n(p, __ATOMIC_RELAXED);
    while (v < cur &&
           !__atomic_compare_exchange_n(p, &cur, v, true, __ATOMIC_RELAXED, __ATOMIC_RELAXED)) {
    }
  }
  static void atomicMax(int* p, int v) {
    int cur = __atomic_load_n(p, __ATOMIC_RELAXED);
    while (v > cur &&
           !__atomic_compare_exchange_n(p, &cur, v, true, __ATOMIC_RELAXED, __ATOMIC_RELAXED)) {
    }
  }
  // Every in-grid voxel of brick b from the bytes `vox` (nullptr: all 255) to 0.
  void engageBrickCleared(const StockView& g, int b, const uint8_t* vox, const CutPrimitive& c,
                          PairEng& acc) const {
    const int bi = b % g.bx, bj = (b / g.bx) % g.by, bk = b / (g.bx * g.by);
    if (c.p1[2] == c.p0[2]) {
      for (int sb = 0; sb < 8; ++sb)
        engageCleared(g, c, bi * kB, bj * kB, bk * kB, vox, (sb & 1) * kS, ((sb >> 1) & 1) * kS,
                      ((sb >> 2) & 1) * kS, acc);
      return;
    }
    for (int lk = 0; lk < kB; ++lk)
      for (int lj = 0; lj < kB; ++lj)
        for (int li = 0; li < kB; ++li) {
          const int i = bi * kB + li, j = bj * kB + lj, k = bk * kB + lk;
          if (i >= g.nx || j >= g.ny || k >= g.nz) continue;
          const uint8_t old = vox ? vox[li + kB * (lj + kB * lk)] : uint8_t(255);
          if (old)
            engage(c, g.ox + g.voxel * i, g.oy + g.voxel * j, g.oz + g.voxel * k, old, 0, acc);
        }
  }

  // The 4³ sub-block at (si, sj, sk) of the brick whose first voxel is (i0, j0, k0), bytes `vox`
  // (nullptr: all 255), all going to 0: the same record as engage() voxel by voxel, with the
  // atomics of a level primitive gathered per bin.
  void engageCleared(const StockView& g, const CutPrimitive& c, int i0, int j0, int k0,
                     const uint8_t* vox, int si, int sj, int sk, PairEng& acc) const {
    const EngageView& e = *eng_;
    const uint32_t first = e.binStart[c.move], nb = e.binStart[c.move + 1] - first;
    if (nb == 0) return;
    const double v = g.voxel;
    auto byteAt = [&](int li, int lj, int lk) {
      return vox ? vox[li + kB * (lj + kB * lk)] : uint8_t(255);
    };
    auto inGrid = [&](int li, int lj, int lk) {
      return i0 + li < g.nx && j0 + lj < g.ny && k0 + lk < g.nz;
    };
    if (c.p1[2] != c.p0[2]) {
      for (int lk = sk; lk < sk + kS; ++lk)
        for (int lj = sj; lj < sj + kS; ++lj)
          for (int li = si; li < si + kS; ++li) {
            const uint8_t old = byteAt(li, lj, lk);
            if (old && inGrid(li, lj, lk))
              engage(c, g.ox + v * (i0 + li), g.oy + v * (j0 + lj), g.oz + v * (k0 + lk), old, 0,
                     acc);
          }
      return;
    }
    // Level: each voxel's bin and heights exactly as engage() would give them, gathered in a
    // small window of bins and added once per bin.
    constexpr int kW = 32;
    unsigned long long wm[kW] = {};
    int wlo[kW], whi[kW];
    for (int w = 0; w < kW; ++w) {
      wlo[w] = std::numeric_limits<int>::max();
      whi[w] = std::numeric_limits<int>::min();
    }
    int slo = std::numeric_limits<int>::max(), shi = std::numeric_limits<int>::min();
    long base = -1;
    unsigned long long mass1 = 0;
    const double inv = 8.0 / v;
    // Untilted and above the profile's top (the straight flank), a column's voxels share the
    // bin and the lateral offset: one search per column.
    const bool untilted = c.ca == 1 && c.sa == 0;
    const ToolShape& ts = tools_[c.tool];
    for (int lj = sj; lj < sj + kS; ++lj)
      for (int li = si; li < si + kS; ++li) {
        bool have = false;
        uint32_t cbin = 0;
        double clat = 0;
        const int n = k0 + sk < g.nz ? std::min(kS, g.nz - (k0 + sk)) : 0;
        bool full = untilted && n > 0 && i0 + li < g.nx && j0 + lj < g.ny;
        for (int lk = sk; full && vox && lk < sk + n; ++lk) full = byteAt(li, lj, lk) == 255;
        if (full) {
          // A column of material (every voxel 255, all crossing): one search, no voxel loop.
          const double z0 = g.oz + v * (k0 + sk);
          double h, lat;
          engageLocate(ts, c, g.ox + v * (i0 + li), g.oy + v * (j0 + lj), z0, nb, &cbin, &h, &lat);
          if (h >= ts.p3z) {
            const unsigned long long dm = (unsigned long long)n * (e.massOf[255] - e.massOf[0]);
            if (nb == 1) {
              mass1 += dm;
            } else {
              if (base < 0) base = std::max(0L, long(cbin) - kW / 2);
              const long w = long(cbin) - base;
              const int hq0 = int(std::floor(h * inv)),
                        hq1 = int(std::floor((h + v * (n - 1)) * inv));
              if (w >= 0 && w < kW) {
                wm[w] += dm;
                wlo[w] = std::min(wlo[w], hq0);
                whi[w] = std::max(whi[w], hq1);
              } else {
                __atomic_fetch_add(&e.mass[first + cbin], dm, __ATOMIC_RELAXED);
                atomicMin(&e.hlo[first + cbin], hq0);
                atomicMax(&e.hhi[first + cbin], hq1);
              }
            }
            if (nb == 1) {
              const int hq0 = int(std::floor(h * inv)),
                        hq1 = int(std::floor((h + v * (n - 1)) * inv));
              if (base < 0) base = 0;
              wlo[0] = std::min(wlo[0], hq0);
              whi[0] = std::max(whi[0], hq1);
            }
            const int sq = int(std::floor(lat * inv));
            slo = std::min(slo, sq);
            shi = std::max(shi, sq);
            continue;
          }
        }
        for (int lk = sk; lk < sk + kS; ++lk) {
          const uint8_t old = byteAt(li, lj, lk);
          if (!old || !inGrid(li, lj, lk)) continue;
          const unsigned long long dm = e.massOf[old] - e.massOf[0];
          const bool crossed = old >= 128;
          if (nb == 1 && !crossed) {
            mass1 += dm;
            continue;
          }
          const double z = g.oz + v * (k0 + lk);
          uint32_t bin = 0;
          double h, lat;
          if (have) {
            bin = cbin;
            lat = clat;
            h = z - c.p0[2];
          } else {
            engageLocate(ts, c, g.ox + v * (i0 + li), g.oy + v * (j0 + lj), z, nb, &bin, &h, &lat);
            if (untilted && h >= ts.p3z) {
              have = true;
              cbin = bin;
              clat = lat;
            }
          }
          if (nb == 1) mass1 += dm;
          if (base < 0) base = std::max(0L, long(bin) - kW / 2);
          const long w = long(bin) - base;
          const bool inWin = w >= 0 && w < kW;
          if (nb > 1) {
            if (inWin)
              wm[w] += dm;
            else
              __atomic_fetch_add(&e.mass[first + bin], dm, __ATOMIC_RELAXED);
          }
          if (!crossed) continue;
          const int hq = int(std::floor(h * inv)), sq = int(std::floor(lat * inv));
          slo = std::min(slo, sq);
          shi = std::max(shi, sq);
          if (inWin) {
            wlo[w] = std::min(wlo[w], hq);
            whi[w] = std::max(whi[w], hq);
          } else {
            atomicMin(&e.hlo[first + bin], hq);
            atomicMax(&e.hhi[first + bin], hq);
          }
        }
      }
    acc.acc += mass1;
    if (base >= 0)
      for (int w = 0; w < kW; ++w) {
        const size_t b = first + size_t(base) + size_t(w);
        if (wm[w]) __atomic_fetch_add(&e.mass[b], wm[w], __ATOMIC_RELAXED);
        if (whi[w] >= wlo[w]) {
          atomicMin(&e.hlo[b], wlo[w]);
          atomicMax(&e.hhi[b], whi[w]);
        }
      }
    if (shi >= slo) {
      atomicMin(&e.slo[c.move], slo);
      atomicMax(&e.shi[c.move], shi);
    }
  }

  Stock& stock_;
  std::vector<ToolShape> tools_;
  const EngageView* eng_ = nullptr;
  double mlo_[3], mhi_[3], mr_;
  std::vector<uint64_t> keys_;
  std::vector<std::pair<size_t, size_t>> groups_;
  std::vector<std::vector<uint64_t>> per_, perTmp_;  // per-thread pair keys and sort buffers
};

}  // namespace

std::unique_ptr<RemovalBackend> makeCpuRemoval(Stock& stock, std::vector<ToolShape> tools,
                                               uint32_t rotaryAxis) {
  return std::make_unique<CpuRemoval>(stock, std::move(tools), rotaryAxis);
}

}  // namespace voxcam::simulator
