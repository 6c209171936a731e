#include "simulator/collision.h"

#include <algorithm>
#include <atomic>
#include <cmath>

#include "core/errors.h"

#if defined(VOXCAM_HAVE_OPENMP)
#include <omp.h>
#endif

namespace voxcam::simulator {

using namespace detail;

namespace {

void addPart(CheckShape& s, double z0, double z1, double r0, double r1, int cls) {
  if (!(z1 > z0) || !(std::max(r0, r1) > 0)) return;
  if (s.n >= kMaxParts)
    throw InputError("the tool assembly has more than " + std::to_string(kMaxParts) +
                     " holder, spindle, shank and neck parts");
  CheckPart& p = s.part[s.n++];
  p.z0 = z0;
  p.z1 = z1;
  p.r0 = r0;
  p.r1 = r1;
  p.cls = cls;
  p.widening = r1 >= r0 ? 1 : 0;
}

inline void atomicMinU64(unsigned long long& a, unsigned long long v) {
  std::atomic_ref<unsigned long long> r(a);
  unsigned long long cur = r.load();
  while (v < cur && !r.compare_exchange_weak(cur, v)) {
  }
}
inline void atomicMaxU32(unsigned int& a, unsigned int v) {
  std::atomic_ref<unsigned int> r(a);
  unsigned int cur = r.load();
  while (v > cur && !r.compare_exchange_weak(cur, v)) {
  }
}
inline void atomicAddU64(unsigned long long& a, unsigned long long v) {
  std::atomic_ref<unsigned long long>(a).fetch_add(v);
}

}  // namespace

CheckShape makeCheckShape(const Cutter& cutter, bool withCutter) {
  CheckShape s{};
  const ToolAssembly& as = cutter.assembly();
  const double flute = std::max(cutter.fluteLength(), cutter.profileHeight());
  const double stick = cutter.length();
  const bool neck = as.neckDiameter > 0 && as.neckLength > flute;
  const double neckTop = neck ? std::min(as.neckLength, stick) : flute;
  if (neck) addPart(s, flute, neckTop, as.neckDiameter / 2, as.neckDiameter / 2, kClsNeck);
  const double shankR = cutter.shankRadius() > 0 ? cutter.shankRadius() : cutter.radius();
  addPart(s, neckTop, stick, shankR, shankR, kClsShank);
  double z = stick;
  for (const RevolvedSegment& g : as.holder) {
    addPart(s, z, z + g.h, g.d / 2, g.dTop / 2, kClsHolder);
    z += g.h;
  }
  for (const RevolvedSegment& g : as.spindle) {
    addPart(s, z, z + g.h, g.d / 2, g.dTop / 2, kClsSpindle);
    z += g.h;
  }
  s.cutter = withCutter ? 1 : 0;
  s.cutterRadius = cutter.radius();
  s.cutterTop = flute;
  s.stickout = stick;
  s.hasHolder = (!as.holder.empty() || !as.spindle.empty()) ? 1 : 0;
  s.radius = withCutter ? cutter.radius() : 0;
  s.zLow = withCutter ? 0 : 1e30;
  s.zHigh = withCutter ? flute : -1e30;
  for (int i = 0; i < s.n; ++i) {
    s.radius = std::max({s.radius, s.part[i].r0, s.part[i].r1});
    s.zLow = std::min(s.zLow, s.part[i].z0);
    s.zHigh = std::max(s.zHigh, s.part[i].z1);
  }
  if (s.n == 0 && !withCutter) s.zLow = s.zHigh = 0;
  return s;
}

void clearResults(CheckResult* out, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    for (int k = 0; k < kNumCls; ++k) {
      out[i].minKey[k] = kNoGap;
      out[i].volume[k] = 0;
    }
    out[i].needKey = 0;
    out[i].pad = 0;
  }
}

namespace {

// One unit of one primitive over its brick box; `parallel`: OpenMP over the bricks (a lone
// primitive), else serial (the caller spreads the primitives over the threads).
void checkUnit(const StockView& g, const double* mlo, const double* mhi, double mr,
               const CheckShape& s, const ToolShape& ts, const CutPrimitive& c, int u,
               double horizon, bool parallel, CheckResult& res) {
  const double v = g.voxel, w = g.w;
  const double hd = 0.5 * std::sqrt(3.0) * (kB - 1) * v;
  constexpr int kS = kB / 2;
  const double hd4 = 0.5 * std::sqrt(3.0) * (kS - 1) * v;
  const double tolB = brickTolerance(v), tolV = voxelTolerance(v);
  const BrickRange r = checkBricks(g, unitBox(s, u), c, mlo, mhi, mr, horizon);
  if (r.empty()) return;
  const int ni = r.i1 - r.i0 + 1, nj = r.j1 - r.j0 + 1, nk = r.k1 - r.k0 + 1;
  const int64_t total = int64_t(ni) * nj * nk;
  // Does a test point with this reach record anything (every gap within it is above H if not)?
  const auto anyAt = [&](double x, double y, double z, double reach) {
    unsigned long long key[kNumCls], vol[kNumCls];
    unsigned int need;
    checkVoxel(s, ts, c, x, y, z, w + reach + tolB, horizon, v, tolB, 0, u, key, vol, &need);
    for (int k = 0; k < kNumCls; ++k)
      if (key[k] != kNoGap) return true;
    return false;
  };
#pragma omp parallel for schedule(dynamic, 16) if (parallel)
  for (int64_t q = 0; q < total; ++q) {
    const int bi = r.i0 + int(q % ni), bj = r.j0 + int((q / ni) % nj),
              bk = r.k0 + int(q / (int64_t(ni) * nj));
    const int b = bi + g.bx * (bj + g.by * bk);
    const uint32_t t = g.table[b];
    if (t == kTagOutside) continue;
    // The brick's centre, then its 4³ sub-blocks' (sm = w + half-diagonal: every voxel's gap
    // is at least the test's), as the removal culls.
    if (!anyAt(g.ox + v * (bi * kB + 0.5 * (kB - 1)), g.oy + v * (bj * kB + 0.5 * (kB - 1)),
               g.oz + v * (bk * kB + 0.5 * (kB - 1)), hd))
      continue;
    const uint8_t* vox = t >= 2 ? g.pool + size_t(t - 2) * kBV : nullptr;
    unsigned long long bestKey[kNumCls], sumVol[kNumCls];
    for (int k = 0; k < kNumCls; ++k) {
      bestKey[k] = kNoGap;
      sumVol[k] = 0;
    }
    unsigned int bestNeed = 0;
    for (int sb = 0; sb < 8; ++sb) {
      const int si = (sb & 1) * kS, sj = ((sb >> 1) & 1) * kS, sk = ((sb >> 2) & 1) * kS;
      if (!anyAt(g.ox + v * (bi * kB + si + 0.5 * (kS - 1)),
                 g.oy + v * (bj * kB + sj + 0.5 * (kS - 1)),
                 g.oz + v * (bk * kB + sk + 0.5 * (kS - 1)), hd4))
        continue;
      for (int lk = sk; lk < sk + kS; ++lk)
        for (int lj = sj; lj < sj + kS; ++lj)
          for (int li = si; li < si + kS; ++li) {
            const int l = li + kB * (lj + kB * lk);
            const int i = bi * kB + li, j = bj * kB + lj, k = bk * kB + lk;
            if (i >= g.nx || j >= g.ny || k >= g.nz) continue;
            const uint8_t byte = vox ? vox[l] : uint8_t(255);
            if (byte == 0) continue;
            unsigned long long key[kNumCls], vol[kNumCls];
            unsigned int need;
            checkVoxel(s, ts, c, g.ox + v * i, g.oy + v * j, g.oz + v * k, decodeTarget(byte, w),
                       horizon, v, tolV, uint32_t(b) * uint32_t(kBV) + uint32_t(l), u, key, vol,
                       &need);
            for (int cl = 0; cl < kNumCls; ++cl) {
              bestKey[cl] = std::min(bestKey[cl], key[cl]);
              sumVol[cl] += vol[cl];
            }
            bestNeed = std::max(bestNeed, need);
          }
    }
    for (int cl = 0; cl < kNumCls; ++cl) {
      if (bestKey[cl] != kNoGap) atomicMinU64(res.minKey[cl], bestKey[cl]);
      if (sumVol[cl]) atomicAddU64(res.volume[cl], sumVol[cl]);
    }
    if (bestNeed) atomicMaxU32(res.needKey, bestNeed);
  }
}

}  // namespace

void checkCpu(const StockView& g, const double* mlo, const double* mhi, double mr,
              const CheckShape* shapes, const ToolShape* tools, const CutPrimitive* prims, size_t n,
              double horizon, CheckResult* out) {
  clearResults(out, n);
  // A group's primitives over the threads (one parallel region per group); a lone primitive
  // spreads its bricks instead.
  const bool lone = n == 1;
#pragma omp parallel for schedule(dynamic, 1) if (!lone)
  for (int64_t p = 0; p < int64_t(n); ++p) {
    const CutPrimitive& c = prims[p];
    const CheckShape& s = shapes[c.tool];
    for (int u = 0; u < checkUnits(s); ++u)
      checkUnit(g, mlo, mhi, mr, s, tools[c.tool], c, u, horizon, lone, out[p]);
  }
}

const char* collisionClassName(int cls) {
  static const char* names[kNumClasses] = {"holder", "spindle", "shank",   "neck",
                                           "flutes", "rapid",   "fixture", "travel"};
  return cls >= 0 && cls < kNumClasses ? names[cls] : "?";
}

void Collisions::add(CollisionEvent e) {
  const size_t n = ++counts[e.cls];
  if (n > maxEvents) return;
  events.push_back(std::move(e));
}

void Collisions::addTravel(int line, const std::string& tool, const Vec3d& at,
                           const std::string& message) {
  CollisionEvent e;
  e.cls = "travel";
  e.tool = tool;
  e.line = line;
  e.at = at;
  e.message = message;
  add(std::move(e));
}

size_t Collisions::count() const {
  size_t n = 0;
  for (const auto& [k, c] : counts) n += c;
  return n;
}

nlohmann::json Collisions::toJson() const {
  nlohmann::json byClass = nlohmann::json::object();
  for (const char* k : {"holder", "spindle", "shank", "neck", "rapid", "fixture", "travel"}) {
    const auto it = counts.find(k);
    byClass[k] = it == counts.end() ? 0 : it->second;
  }
  nlohmann::json ev = nlohmann::json::array();
  for (const CollisionEvent& e : events) {
    nlohmann::json j = {{"class", e.cls},        {"tool", e.tool},
                        {"line", e.line},        {"at", {e.at.x(), e.at.y(), e.at.z()}},
                        {"depth_mm", e.depthMm}, {"volume_mm3", e.volumeMm3}};
    if (!e.part.empty()) j["part"] = e.part;
    if (!e.message.empty()) j["message"] = e.message;
    ev.push_back(j);
  }
  nlohmann::json clear = nlohmann::json::object(), need = nlohmann::json::object();
  for (const auto& [tool, c] : perTool) {
    nlohmann::json t = nlohmann::json::object();
    t["holder"] = c.holder ? nlohmann::json(*c.holder) : nlohmann::json(nullptr);
    t["shank"] = c.shank ? nlohmann::json(*c.shank) : nlohmann::json(nullptr);
    t["line"] = c.line > 0 ? nlohmann::json(c.line) : nlohmann::json(nullptr);
    clear[tool] = t;
    if (c.hasHolder)
      need[tool] = c.neededStickout ? nlohmann::json(*c.neededStickout) : nlohmann::json(nullptr);
  }
  return {{"count", count()},          {"by_class", byClass},        {"events", ev},
          {"min_clearance_mm", clear}, {"needed_stickout_mm", need}, {"horizon_mm", horizonMm}};
}

}  // namespace voxcam::simulator
