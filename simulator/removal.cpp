#include "simulator/removal.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/errors.h"
#include "gcode/arc.h"
#if defined(VOXCAM_HAVE_CUDA)
#include "simulator/removal_cuda.h"
#endif

namespace voxcam::simulator {

namespace {
constexpr size_t kMaxPrimitivesPerMove = 10'000'000;
}

ToolShape makeToolShape(const Cutter& cutter, double overlapMm) {
  const CutterParams& p = cutter.params();
  ToolShape s{};
  s.sb1 = std::sin(p.beta1);
  s.cb1 = std::cos(p.beta1);
  s.sb2 = std::sin(p.beta2);
  s.cb2 = std::cos(p.beta2);
  s.p1r = p.R1;
  s.p1z = p.R1 * std::tan(p.beta1);
  s.r2 = p.R2;
  s.rc = p.R1 - p.R2 * s.sb1;
  s.zc = s.p1z + p.R2 * s.cb1;
  s.p2r = s.rc + p.R2 * s.cb2;
  s.p2z = s.zc - p.R2 * s.sb2;
  s.p3r = s.p2r + p.L * std::tan(p.beta2);
  s.p3z = s.p2z + p.L;
  const double flute = std::max(cutter.fluteLength(), s.p3z);
  s.fluteTop = flute;
  const double top = cutter.length();
  const double shankR = cutter.shankRadius() > 0 ? cutter.shankRadius() : s.p3r;
  // Lowest height where the cutting profile is at least `r` wide: a narrower cylinder above the
  // flutes may reach down to there without poking out of the cutting body.
  auto profileReaches = [&](double r) {
    if (r > s.p3r) return s.p3z;
    double a = 0, b = s.p3z;
    for (int it = 0; it < 80; ++it) {
      const double m = 0.5 * (a + b);
      (detail::profileRadius(s, m) >= r ? b : a) = m;
    }
    return b;
  };
  const ToolAssembly& as = cutter.assembly();
  // The piece right above the flutes: the neck when there is one, else the shank.
  const bool neck = as.neckDiameter > 0 && as.neckLength > flute;
  const double aboveR = neck ? as.neckDiameter / 2 : shankR;
  const double aboveTop = neck ? std::min(as.neckLength, top) : top;
  s.neckR = 0;
  s.neckBottom = s.neckTop = flute;
  if (aboveTop > flute) {
    double bottom;
    if (aboveR >= s.p3r) {
      // The narrower cutting body reaches up into the piece above.
      s.cutTop = flute + std::min(overlapMm, aboveTop - flute);
      bottom = flute;
    } else {
      // The narrower piece reaches down into the flutes, but not below where the profile is
      // at least as wide as it (it would poke out of the cutting body there).
      s.cutTop = flute;
      bottom = std::max(flute - overlapMm, profileReaches(aboveR));
    }
    if (neck) {
      s.neckR = aboveR;
      s.neckBottom = bottom;
      s.neckTop = aboveTop;
      if (top > aboveTop) {
        s.shankR = shankR;
        s.shankTop = top;
        if (shankR >= s.neckR) {
          s.neckTop = std::min(aboveTop + overlapMm, top);
          s.shankBottom = aboveTop;
        } else {
          s.shankBottom = std::max(aboveTop - overlapMm, s.neckBottom);
        }
      } else {
        s.shankR = 0;
        s.shankBottom = s.shankTop = top;
      }
    } else {
      s.shankR = shankR;
      s.shankTop = top;
      s.shankBottom = bottom;
    }
  } else {
    s.shankR = 0;
    s.cutTop = flute;
    s.shankBottom = s.shankTop = flute;
  }
  s.radius = std::max({s.p3r, s.shankR, s.neckR});
  s.ball = (p.R1 == 0 && p.R2 > 0 && p.beta1 == 0 && p.beta2 == 0 && p.L == 0) ? 1 : 0;
  // The rounded top of the "vertical capsule" (cutTop + R) must lie inside the shank.
  if (s.ball && s.shankR >= s.p3r && s.shankTop >= s.cutTop + s.r2 && s.neckR == 0) s.ball = 2;
  return s;
}

namespace {

// appendPrimitives for a move whose angle (A, or B moved there) is its 4th coordinate.
void appendTurned(const gcode::Move& m, uint32_t moveIndex, uint32_t toolIndex,
                  const ToolShape& tool, const PrimitiveContext& ctx,
                  std::vector<CutPrimitive>& out) {
  // Fast path: a straight move without A rotation is one primitive, the same one the general
  // code below builds, without its point list (a heap allocation per move) and, at A = +0, without
  // cos/sin calls: appending was ~80 ms per 1M finishing moves, a quarter of the GPU target.
  if (m.kind != gcode::MoveKind::Arc && std::abs(degToRad(m.to[3] - m.from[3])) < 1e-12) {
    CutPrimitive c{};
    c.move = moveIndex;
    c.tool = toolIndex;
    c.axis = ctx.axis;
    for (int a = 0; a < 3; ++a) {
      c.p0[a] = m.from[a];
      c.p1[a] = m.to[a];
    }
    c.a = degToRad(m.from[3]);
    if (c.a == 0 && !std::signbit(c.a)) {
      c.ca = 1;  // std::cos(+0) and std::sin(+0) exactly
      c.sa = 0;
    } else {
      c.ca = std::cos(c.a);
      c.sa = std::sin(c.a);
    }
    out.push_back(c);
    return;
  }
  const double eps = 0.05 * ctx.voxel;  // pose error budget of rotary sub-steps
  std::vector<Vec4d> pts;
  if (m.kind == gcode::MoveKind::Arc) {
    // Chords lie inside the arc by up to their sagitta; 0.01 voxel keeps a ring groove's walls
    // within 0.03 voxel of the true torus (0.05 voxel did not: measured 0.035 voxel).
    pts = gcode::linearizeArc(m, 0.01 * ctx.voxel);
  } else {
    pts.push_back(m.to);
  }
  const size_t before = out.size();
  Vec4d q0 = m.from;
  for (const Vec4d& q1 : pts) {
    const double da = degToRad(q1[3] - q0[3]);
    CutPrimitive c{};
    c.move = moveIndex;
    c.tool = toolIndex;
    c.axis = ctx.axis;
    if (std::abs(da) < 1e-12) {
      for (int a = 0; a < 3; ++a) {
        c.p0[a] = q0[a];
        c.p1[a] = q1[a];
      }
      c.a = degToRad(q0[3]);
      c.ca = std::cos(c.a);
      c.sa = std::sin(c.a);
      out.push_back(c);
    } else {
      // Farthest body point from the tip that can be inside material: heights up to Rs − z_tip.
      const double rs = ctx.materialRadius;
      const double top = std::max(tool.cutTop, tool.shankR > 0 ? tool.shankTop : 0.0);
      const double h = std::clamp(rs - std::min(q0[2], q1[2]), 0.0, top);
      const double ell = std::hypot(h, tool.radius);
      // ℓ·δ/2 + Rs·δ²/8 <= eps
      const double qa = std::max(rs, 1e-9) / 8, qb = ell / 2;
      const double delta = (-qb + std::sqrt(qb * qb + 4 * qa * eps)) / (2 * qa);
      const double steps = std::ceil(std::abs(da) / delta);
      if (!(steps < double(kMaxPrimitivesPerMove)))
        throw ResourceError("a rotary move needs more than 10^7 sub-steps at voxel " +
                            std::to_string(ctx.voxel) + " mm");
      const int n = std::max(1, int(steps));
      for (int i = 0; i < n; ++i) {
        const double t0 = double(i) / n, t1 = double(i + 1) / n;
        const Vec4d s0 = q0 + t0 * (q1 - q0), s1 = q0 + t1 * (q1 - q0);
        const double a0 = degToRad(s0[3]), a1 = degToRad(s1[3]), am = 0.5 * (a0 + a1);
        // Poses at the sub-step ends expressed in the frame of the mid angle.
        const double r0 = a0 - am, r1 = a1 - am;
        c.a = am;
        c.ca = std::cos(am);
        c.sa = std::sin(am);
        // The tip at angle a0 seen from the frame at am: turned by r0 = a0 − am (toWorkpiece).
        detail::toWorkpiece(ctx.axis, std::cos(r0), std::sin(r0), s0[0], s0[1], s0[2], c.p0);
        detail::toWorkpiece(ctx.axis, std::cos(r1), std::sin(r1), s1[0], s1[1], s1[2], c.p1);
        out.push_back(c);
      }
    }
    if (out.size() - before > kMaxPrimitivesPerMove)
      throw ResourceError("a move needs more than 10^7 cut primitives");
    q0 = q1;
  }
}

}  // namespace

void appendPrimitives(const gcode::Move& move, uint32_t moveIndex, uint32_t toolIndex,
                      const ToolShape& tool, const PrimitiveContext& ctx,
                      std::vector<CutPrimitive>& out) {
  // The kernels turn the frame about one axis per program (ctx.axis): a move that turns another
  // one would be cut wrong, so it is refused (the jobs choose the axis from the program,
  // rotary_table.h, and fold a C table away before this).
  const bool turnsA = move.from[3] != 0.0 || move.to[3] != 0.0;
  const bool turnsB = move.fromBC[0] != 0.0 || move.toBC[0] != 0.0;
  const bool turnsC = move.fromBC[1] != 0.0 || move.toBC[1] != 0.0;
  if (turnsC || (turnsA && ctx.axis != 0) || (turnsB && ctx.axis != 1)) {
    std::string msg = "the move turns ";
    msg += turnsC ? "C" : turnsA ? "A" : "B";
    msg +=
        ", which this simulation was not set up for (one of A or B per program; a C table is "
        "folded into the moves first)";
    throw InputError(msg, SourceLocation{"", move.line, 0});
  }
  if (ctx.axis == 1 && turnsB) {
    // Under B the angle travels in the move's 4th coordinate, as A's does (A is zero then).
    gcode::Move asB = move;
    asB.from[3] = move.fromBC[0];
    asB.to[3] = move.toBC[0];
    appendTurned(asB, moveIndex, toolIndex, tool, ctx, out);
  } else {
    appendTurned(move, moveIndex, toolIndex, tool, ctx, out);
  }
}

std::unique_ptr<RemovalBackend> makeRemoval(Backend requested, Stock& stock,
                                            std::vector<ToolShape> tools, uint32_t rotaryAxis) {
  const Backend b = resolveBackend(requested);
  if (b == Backend::Cuda) return makeCudaRemoval(stock, std::move(tools), rotaryAxis);
  return makeCpuRemoval(stock, std::move(tools), rotaryAxis);
}

#if defined(VOXCAM_HAVE_CUDA)
namespace {

// Host side of the CUDA backend: the device core (removal_cuda.cu) plus the Stock it mirrors.
// After syncAndCompact the host layout differs from the device's (bricks moved, slots freed), so
// the core is dropped there and a later apply() uploads the stock again.
class CudaRemoval final : public RemovalBackend {
 public:
  CudaRemoval(Stock& stock, std::vector<ToolShape> tools, uint32_t rotaryAxis)
      : stock_(stock), tools_(std::move(tools)), axis_(rotaryAxis) {
    makeCore();
  }
  Backend backend() const override { return Backend::Cuda; }
  // 64k primitives: a 1M-move program is ~16 batches, not 123 (each costs two host
  // synchronisations and a tail where the cut kernel's blocks run out of bricks).
  size_t preferredBatch() const override { return 65536; }
  void apply(const CutPrimitive* prims, size_t n, PrimResult* results) override {
    if (!core_) makeCore();
    guard([&] { core_->apply(prims, n, results); });
  }
  void check(const CutPrimitive* prims, size_t n, const detail::CheckShape* shapes, size_t nShapes,
             double horizon, detail::CheckResult* out) override {
    if (!core_) makeCore();
    guard([&] { core_->checkCollisions(prims, n, shapes, nShapes, horizon, out); });
  }
  void sync() override {
    if (!core_) return;  // the host is current
    guard([&] {
      const size_t used = core_->usedSlots();
      stock_.poolMut().resize(used * detail::kBV);
      stock_.movePoolMut().resize(used * detail::kBV);
      core_->download(stock_.tableMut().data(), stock_.poolMut().data(),
                      stock_.movePoolMut().data(), used);
      stock_.rebuildFreeList();
    });
  }
  void syncAndCompact() override {
    if (!core_) {
      stock_.compact();
      return;
    }
    bool done = false;
    guard([&] {
      // The host stock is untouched while the device holds it: it still has the slots it
      // uploaded (and its free list); the device appended its new slots after them.
      const size_t hostSlots = stock_.pool().size() / detail::kBV;
      const size_t used = std::max(core_->usedSlots(), hostSlots);
      std::vector<uint8_t> verdict(stock_.table().size());
      std::vector<uint32_t> dest;  // device slot -> host slot
      done = core_->downloadForCompact(
          stock_.tableMut().data(), verdict.data(),
          [&] { placeSlots(verdict.data(), hostSlots, used, dest); },
          [&](const uint32_t* slots, size_t n, const uint8_t* bytes, const uint32_t* mvs) {
            uint8_t* pool = stock_.poolMut().data();
            uint32_t* moves = stock_.movePoolMut().data();
#pragma omp parallel for schedule(static, 64)
            for (int64_t i = 0; i < int64_t(n); ++i) {
              const size_t d = dest[slots[i]];
              std::memcpy(pool + d * detail::kBV, bytes + size_t(i) * detail::kBV, detail::kBV);
              std::memcpy(moves + d * detail::kBV, mvs + size_t(i) * detail::kBV,
                          detail::kBV * sizeof(uint32_t));
            }
          });
      if (done) stock_.rebuildFreeList();
    });
    if (!done) {  // the v0 pipeline: everything down, compacted on the host
      sync();
      stock_.compact();
    }
    core_.reset();  // frees the device memory; the layouts differ from here on
  }

 private:
  void makeCore() {
    const Aabb mb = stock_.materialBounds();
    double mlo[3], mhi[3];
    for (int a = 0; a < 3; ++a) {
      mlo[a] = mb.empty() ? -1e300 : mb.min[a];
      mhi[a] = mb.empty() ? 1e300 : mb.max[a];
    }
    detail::StockView geom = stock_.mutableView();
    // Which slots' attribution holds a move (a fresh blank's holds none): the rest need no copy.
    const size_t slots = stock_.pool().size() / detail::kBV;
    std::vector<uint8_t> movesSet(slots, 0);
    const uint32_t* mv = stock_.movePool().data();
#pragma omp parallel for schedule(static, 256)
    for (int64_t s = 0; s < int64_t(slots); ++s) {
      const uint32_t* m = mv + size_t(s) * detail::kBV;
      uint32_t all = detail::kNoMove;
      for (int i = 0; i < detail::kBV; ++i) all &= m[i];
      movesSet[size_t(s)] = all != detail::kNoMove;
    }
    guard([&] {
      core_ = std::make_unique<detail::CudaRemovalCore>(
          geom, stock_.table().data(), stock_.table().size(), stock_.pool().data(),
          stock_.movePool().data(), slots, tools_.data(), tools_.size(), mlo, mhi,
          stock_.materialRadius(axis_), movesSet.data());
    });
  }

  // With the device's table and verdicts on the host, before any slot comes down: frees the
  // bricks the verdicts free (tags), and moves the kept bricks of the slots the device appended
  // (>= hostSlots) into the host's free slots (its free list and the freed bricks'), lowest
  // first in table order, the rest to the end; the pools grow only by what is left, so the
  // host does not first-touch memory for bricks the cut added where it freed others (the
  // device never recycles a slot). dest maps every device slot that comes down to its place.
  void placeSlots(const uint8_t* verdict, size_t hostSlots, size_t used,
                  std::vector<uint32_t>& dest) {
    std::vector<uint32_t>& table = stock_.tableMut();
    std::vector<uint8_t> freeMark(hostSlots, 0);
    for (uint32_t f : stock_.freeSlots())
      if (f < hostSlots) freeMark[f] = 1;
    for (size_t b = 0; b < table.size(); ++b) {
      const uint32_t t = table[b];
      if (t < 2 || verdict[b] == detail::kVerdictKeep) continue;
      if (t - 2 < hostSlots) freeMark[t - 2] = 1;
      table[b] = verdict[b] == detail::kVerdictOutside ? detail::kTagOutside
                                                       : detail::kTagInside;
    }
    dest.resize(used);
    for (size_t sl = 0; sl < hostSlots; ++sl) dest[sl] = uint32_t(sl);
    size_t cursor = 0, end = hostSlots;
    for (size_t b = 0; b < table.size(); ++b) {
      const uint32_t t = table[b];
      if (t < 2 || t - 2 < hostSlots) continue;
      while (cursor < hostSlots && !freeMark[cursor]) ++cursor;
      const size_t d = cursor < hostSlots ? cursor++ : end++;
      dest[t - 2] = uint32_t(d);
      table[b] = uint32_t(d) + 2;
    }
    if (end > hostSlots) {
      stock_.poolMut().resize(end * detail::kBV);
      stock_.movePoolMut().resize(end * detail::kBV);
    }
  }

  template <typename F>
  static void guard(F&& f) {
    try {
      f();
    } catch (const Error&) {
      throw;
    } catch (const std::exception& e) {
      throw ResourceError(e.what());
    }
  }
  Stock& stock_;
  std::vector<ToolShape> tools_;
  uint32_t axis_;  // the primitives' rotary axis (materialRadius about it)
  std::unique_ptr<detail::CudaRemovalCore> core_;
};

}  // namespace

std::unique_ptr<RemovalBackend> makeCudaRemoval(Stock& stock, std::vector<ToolShape> tools,
                                                uint32_t rotaryAxis) {
  if (!cudaAvailable()) throw UsageError("no CUDA device found", "--backend cuda");
  return std::make_unique<CudaRemoval>(stock, std::move(tools), rotaryAxis);
}
#else
std::unique_ptr<RemovalBackend> makeCudaRemoval(Stock&, std::vector<ToolShape>, uint32_t) {
  throw UsageError("this voxcam was built without CUDA", "--backend cuda");
}
#endif

}  // namespace voxcam::simulator
