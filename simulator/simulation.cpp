#include "simulator/simulation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "core/errors.h"
#include "core/progress.h"

namespace voxcam::simulator {

namespace {

// "T3", appended piecewise: GCC 12 misfires -Wrestrict on "T" + std::to_string(n) (PR 105329).
std::string tLabel(int n) {
  std::string s = "T";
  s += std::to_string(n);
  return s;
}
constexpr uint8_t kRapidBit = 1, kShankBit = 2, kPlungeBit = 4;
constexpr size_t kProgressMoves = 20000;  // shorter runs stay silent

// The centre of voxel `vid` (brick * 512 + voxel in the brick, collision_impl.h) of a grid.
Vec3d voxelCentre(const StockSpec& spec, uint32_t vid) {
  const Vec3i bd = spec.brickDims();
  const uint32_t b = vid / uint32_t(detail::kBV), l = vid % uint32_t(detail::kBV);
  const int bi = int(b % uint32_t(bd.x())), bj = int((b / uint32_t(bd.x())) % uint32_t(bd.y())),
            bk = int(b / (uint32_t(bd.x()) * uint32_t(bd.y())));
  const int i = bi * detail::kB + int(l % detail::kB),
            j = bj * detail::kB + int((l / detail::kB) % detail::kB),
            k = bk * detail::kB + int(l / (detail::kB * detail::kB));
  return spec.origin + spec.voxel * Vec3d(i, j, k);
}

std::string fmtPoint(const float* p) {
  char b[96];
  std::snprintf(b, sizeof b, "(%.3f, %.3f, %.3f)", p[0], p[1], p[2]);
  return b;
}
}  // namespace

Simulation::Simulation(Stock& stock, std::map<int, Cutter> tools, const SimulationOptions& opts)
    : stock_(stock), tools_(std::move(tools)), opts_(opts) {
  if (tools_.empty()) throw UsageError("simulation needs at least one tool");
  // Cutting body and shank overlap by two ramp widths plus a voxel (removal_impl.h).
  const double overlap = 4 * stock.spec().rampHalfWidth() + stock.spec().voxel;
  for (const auto& [number, cutter] : tools_) {
    shapeOf_[number] = uint32_t(shapes_.size());
    shapes_.push_back(makeToolShape(cutter, overlap));
    checkShapes_.push_back(makeCheckShape(cutter, false));
    fixtureShapes_.push_back(makeCheckShape(cutter, true));
  }
  nShapes_ = uint32_t(shapes_.size());
  checking_ = opts_.collisions;
  // The flutes alone (a checked group is cut with these first): no shank, no neck.
  for (uint32_t i = 0; i < nShapes_; ++i) {
    ToolShape f = shapes_[i];
    f.shankR = 0;
    f.neckR = 0;
    f.shankBottom = f.shankTop = f.fluteTop;
    f.cutTop = f.fluteTop;
    f.radius = f.p3r;
    if (f.ball) f.ball = 1;
    shapes_.push_back(f);
  }
  const Aabb mb = stock.materialBounds();
  for (int a = 0; a < 3; ++a) {
    mlo_[a] = mb.empty() ? -1e300 : mb.min[a];
    mhi_[a] = mb.empty() ? 1e300 : mb.max[a];
  }
  mr_ = stock.materialRadius(opts.rotaryAxis);
  Backend requested = opts.backend;
  if (opts_.engagement) {
    // Only the CPU removal records engagement (removal.h setEngagement).
    if (requested == Backend::Cuda)
      throw UsageError(
          "engagement recording (--engagement, optimize) needs --backend cpu: the "
          "CUDA removal does not record it yet");
    requested = Backend::Cpu;
  }
  backend_ = makeRemoval(requested, stock_, shapes_, opts.rotaryAxis);
  if (opts_.batchPrimitives == 0) opts_.batchPrimitives = backend_->preferredBatch();
  ctx_.voxel = stock.spec().voxel;
  ctx_.materialRadius = mr_;
  ctx_.axis = opts.rotaryAxis;
}

Simulation::~Simulation() = default;

const Cutter& Simulation::cutterFor(int toolNumber) const {
  if (tools_.size() == 1) return tools_.begin()->second;
  const auto it = tools_.find(toolNumber);
  if (it == tools_.end())
    throw InputError("no tool given for T" + std::to_string(toolNumber) + " (--tool T" +
                     std::to_string(toolNumber) + "=SPEC)");
  return it->second;
}

uint32_t Simulation::toolIndex(int toolNumber, int line) {
  if (nShapes_ == 1) return 0;
  const auto it = shapeOf_.find(toolNumber);
  if (it == shapeOf_.end())
    throw InputError("no tool given for T" + std::to_string(toolNumber) + " (--tool T" +
                         std::to_string(toolNumber) + "=SPEC)",
                     SourceLocation{"", line, 0});
  return it->second;
}

void Simulation::run(const gcode::MoveList& moves) {
  const size_t first = moves_.size();
  moves_.insert(moves_.end(), moves.begin(), moves.end());
  cutFrom(first);
}

void Simulation::run(gcode::MoveList&& moves) {
  if (!moves_.empty()) {
    run(static_cast<const gcode::MoveList&>(moves));
    return;
  }
  // The first list is taken over: a copy of 1M moves writes 160 MB into fresh pages, on the
  // order of the GPU's whole cut of them.
  moves_ = std::move(moves);
  moves.clear();
  cutFrom(0);
}

void Simulation::prepareEngagement(size_t first) {
  const double v = stock_.spec().voxel, w = stock_.spec().rampHalfWidth();
  if (massOf_.empty()) {
    massOf_.resize(256);
    for (int b = 0; b < 256; ++b) {
      // Stock::insideVolume's fraction of a voxel for byte b.
      const double sd = (128.0 - b) * w / 128.0;
      massOf_[size_t(b)] = uint32_t(std::lround(65536.0 * std::clamp(0.5 - sd / v, 0.0, 1.0)));
    }
    eng_.binStart.push_back(0);
  }
  for (size_t i = first; i < moves_.size(); ++i) {
    const gcode::Move& m = moves_[i];
    uint32_t nb = 1;
    // A straight 3-axis line is one primitive: one bin per voxel of its horizontal length.
    if (m.kind != gcode::MoveKind::Arc && m.from[3] == m.to[3] &&
        !(opts_.rapidDogleg && m.kind == gcode::MoveKind::Rapid)) {
      const double lh = std::hypot(m.to[0] - m.from[0], m.to[1] - m.from[1]);
      // (short moves, under 8 voxels, keep one: nothing splits them)
      if (lh >= 8 * v) nb = uint32_t(std::clamp(std::ceil(lh / v), 1.0, 65536.0));
    }
    eng_.binStart.push_back(eng_.binStart.back() + nb);
  }
  const size_t bins = eng_.binStart.back();
  eng_.mass.resize(bins, 0);
  eng_.hlo.resize(bins, std::numeric_limits<int>::max());
  eng_.hhi.resize(bins, std::numeric_limits<int>::min());
  eng_.slo.resize(moves_.size(), std::numeric_limits<int>::max());
  eng_.shi.resize(moves_.size(), std::numeric_limits<int>::min());
  engView_.mass = eng_.mass.data();
  engView_.hlo = eng_.hlo.data();
  engView_.hhi = eng_.hhi.data();
  engView_.slo = eng_.slo.data();
  engView_.shi = eng_.shi.data();
  engView_.binStart = eng_.binStart.data();
  engView_.massOf = massOf_.data();
  if (!backend_->setEngagement(&engView_))
    throw UsageError("this removal backend does not record engagement (--backend cpu)");
}

void Simulation::cutFrom(size_t first) {
  const size_t count = moves_.size() - first;
  reported_.resize(moves_.size(), 0);
  if (opts_.engagement) prepareEngagement(first);
  std::unique_ptr<Progress> progress;
  if (opts_.progress && count >= kProgressMoves)
    progress = std::make_unique<Progress>("simulate", count);
  size_t ticked = 0;
  for (size_t i = first; i < moves_.size(); ++i) {
    // Ctrl-C (core/progress.h) with or without a progress display; the backends also stop a
    // long batch early (the stock is then partly cut and the run abandoned).
    if (cancelRequested()) throw CancelledError();
    const gcode::Move& m = moves_[i];
    if (m.fromUnknown) continue;  // the assumed start: nothing known to cut along the way
    // With several tools, motion before the first tool change has no tool in the spindle.
    if (m.tool == 0 && nShapes_ > 1 && !shapeOf_.count(0)) continue;
    const uint32_t t = toolIndex(m.tool, m.line);
    const size_t before = pending_.size();
    appendMove(m, uint32_t(i), t);
    if (checking_) {
      bool any = false;
      for (size_t p = before; p < pending_.size() && !any; ++p) any = risky(pending_[p]);
      if (any) {
        // Everything before this move is cut first; the move joins the checked group.
        group_.insert(group_.end(), pending_.begin() + std::ptrdiff_t(before), pending_.end());
        pending_.resize(before);
        flush();
        if (group_.size() >= opts_.collisionGroup) processGroup();
        continue;
      }
      if (!group_.empty()) {
        std::vector<CutPrimitive> mine(pending_.begin() + std::ptrdiff_t(before), pending_.end());
        pending_.resize(before);
        processGroup();
        pending_.insert(pending_.end(), mine.begin(), mine.end());
      }
    }
    if (pending_.size() >= opts_.batchPrimitives) {
      flush();
      if (progress) {
        progress->tick(i + 1 - first - ticked);
        ticked = i + 1 - first;
      }
    }
  }
  flush();
  processGroup();
  if (progress) progress->set(count);
}

void Simulation::appendMove(const gcode::Move& m, uint32_t index, uint32_t t) {
  if (!(opts_.rapidDogleg && m.kind == gcode::MoveKind::Rapid)) {
    appendPrimitives(m, index, t, shapes_[t], ctx_, pending_);
    return;
  }
  // Dogleg: Z up to the higher end first, then XY (and A) at that height, then Z down.
  const double top = std::max(m.from[2], m.to[2]);
  Vec4d a = m.from, b = m.from, c = m.to, d = m.to;
  b[2] = top;
  c[2] = top;
  const Vec4d pts[4] = {a, b, c, d};
  for (int leg = 0; leg < 3; ++leg) {
    if ((pts[leg + 1] - pts[leg]).norm() <= 1e-12) continue;
    gcode::Move part = m;
    part.from = pts[leg];
    part.to = pts[leg + 1];
    appendPrimitives(part, index, t, shapes_[t], ctx_, pending_);
  }
}

namespace {
// The grid geometry of a spec (no data pointers): what checkBricks needs.
detail::StockView geometryOf(const StockSpec& sp) {
  detail::StockView g{};
  const Vec3i bd = sp.brickDims();
  g.nx = sp.dims.x();
  g.ny = sp.dims.y();
  g.nz = sp.dims.z();
  g.bx = bd.x();
  g.by = bd.y();
  g.bz = bd.z();
  g.ox = sp.origin.x();
  g.oy = sp.origin.y();
  g.oz = sp.origin.z();
  g.voxel = sp.voxel;
  g.w = sp.rampHalfWidth();
  return g;
}
}  // namespace

bool Simulation::risky(const CutPrimitive& c) const {
  const double H = opts_.collisionHorizonMm;
  const CheckShape& cs = checkShapes_[c.tool];
  if (cs.n > 0 &&
      !detail::checkBricks(geometryOf(stock_.spec()), cs, c, mlo_, mhi_, mr_, H).empty())
    return true;
  for (const auto& f : opts_.fixtures) {
    const Aabb fb = f->materialBounds();
    const double lo[3] = {fb.min.x(), fb.min.y(), fb.min.z()};
    const double hi[3] = {fb.max.x(), fb.max.y(), fb.max.z()};
    if (!detail::checkBricks(geometryOf(f->spec()), fixtureShapes_[c.tool], c, lo, hi, 1e300, H)
             .empty())
      return true;
  }
  return false;
}

void Simulation::processGroup() {
  if (group_.empty()) return;
  std::vector<CutPrimitive> flutes = group_;
  for (CutPrimitive& c : flutes) c.tool += nShapes_;
  applyBatch(flutes);
  const size_t n = group_.size();
  checkResults_.resize(n);
  backend_->check(group_.data(), n, checkShapes_.data(), checkShapes_.size(),
                  opts_.collisionHorizonMm, checkResults_.data());
  takeChecks(checkResults_.data(), n, false, stock_.spec());
  for (const auto& f : opts_.fixtures) {
    const Aabb fb = f->materialBounds();
    const double lo[3] = {fb.min.x(), fb.min.y(), fb.min.z()};
    const double hi[3] = {fb.max.x(), fb.max.y(), fb.max.z()};
    Stock& fs = const_cast<Stock&>(*f);  // read only: mutableView is the raw layout
    checkCpu(fs.mutableView(), lo, hi, 1e300, fixtureShapes_.data(), shapes_.data(), group_.data(),
             n, opts_.collisionHorizonMm, checkResults_.data());
    takeChecks(checkResults_.data(), n, true, fs.spec());
  }
  applyBatch(group_);
  primitives_ -= n;  // counted once (the flutes' pass counted them)
  group_.clear();
}

void Simulation::takeChecks(const CheckResult* res, size_t n, bool fixture, const StockSpec& spec) {
  const double voxel = spec.voxel;
  const double contact = voxel / 8;
  for (size_t p = 0; p < n; ++p) {
    const CutPrimitive& c = group_[p];
    const gcode::Move& m = moves_[c.move];
    const std::string tool = tLabel(m.tool);
    ToolClearance& tc = perTool_[tool];
    const Cutter& cutter = cutterFor(m.tool);
    tc.stickout = cutter.length();
    tc.hasHolder = cutter.hasHolder();
    const CheckResult& r = res[p];
    for (int k = 0; k < detail::kNumCls; ++k) {
      if (r.minKey[k] == detail::kNoGap) continue;
      const double gap = detail::unorderFloat(uint32_t(r.minKey[k] >> 32));
      const uint32_t vid = uint32_t(r.minKey[k] & 0xffffffffu);
      const bool holderLike = k == detail::kClsHolder || k == detail::kClsSpindle;
      if (!fixture && k != detail::kClsCutter) {
        std::optional<double>& slot = holderLike ? tc.holder : tc.shank;
        const double g = std::max(gap, 0.0);
        if (!slot || g < *slot) {
          slot = g;
          if (holderLike || !tc.holder) tc.line = m.line;
        }
      }
      if (gap > -contact) continue;
      const int cls = fixture ? kClassFixture : k;
      CollisionEvent e;
      e.cls = collisionClassName(cls);
      e.tool = tool;
      e.line = m.line;
      e.move = c.move;
      e.depthMm = -gap;
      e.volumeMm3 = double(r.volume[k]) * detail::kVolumeUnit * voxel * voxel * voxel;
      if (fixture) e.part = collisionClassName(k);
      e.at = voxelCentre(spec, vid);
      const auto key = std::make_pair(c.move, cls);
      const auto it = eventOf_.find(key);
      if (it != eventOf_.end()) {
        CollisionEvent& old = events_[it->second];
        if (e.depthMm > old.depthMm) {
          old.depthMm = e.depthMm;
          old.at = e.at;
          if (fixture) old.part = e.part;
        }
        old.volumeMm3 += e.volumeMm3;
        continue;
      }
      ++eventCounts_[e.cls];
      if (events_.size() >= 100000) continue;
      eventOf_[key] = events_.size();
      events_.push_back(std::move(e));
    }
    if (!fixture && r.needKey) {
      const double need = detail::unorderFloat(r.needKey);
      if (!tc.neededStickout || need > *tc.neededStickout) tc.neededStickout = need;
    }
  }
}

void Simulation::flush() {
  applyBatch(pending_);
  pending_.clear();
}

void Simulation::applyBatch(std::vector<CutPrimitive>& prims) {
  if (prims.empty()) return;
  results_.resize(prims.size());
  backend_->apply(prims.data(), prims.size(), results_.data());
  if (cancelRequested()) throw CancelledError();
  primitives_ += prims.size();
  for (size_t p = 0; p < prims.size(); ++p) {
    const PrimResult& r = results_[p];
    if (!r.flags) continue;
    const uint32_t mi = prims[p].move;
    const gcode::Move& m = moves_[mi];
    if ((r.flags & detail::kFlagChanged) && m.kind == gcode::MoveKind::Rapid &&
        !(reported_[mi] & kRapidBit)) {
      reported_[mi] |= kRapidBit;
      addFinding("rapid_in_stock", mi, r.at,
                 "rapid move cuts material at " + fmtPoint(r.at));
      if (checking_) {
        CollisionEvent e;
        e.cls = "rapid";
        e.tool = tLabel(m.tool);
        e.line = m.line;
        e.move = mi;
        e.at = Vec3d(r.at[0], r.at[1], r.at[2]);
        ++eventCounts_[e.cls];
        if (events_.size() < 100000) {
          eventOf_[std::make_pair(mi, int(kClassRapid))] = events_.size();
          events_.push_back(std::move(e));
        }
      }
    }
    if ((r.flags & detail::kFlagShank) && !(reported_[mi] & kShankBit)) {
      reported_[mi] |= kShankBit;
      addFinding("shank_contact", mi, r.at,
                 "tool shank above the flutes touches material at " + fmtPoint(r.at));
    }
    if ((r.flags & detail::kFlagChanged) && m.kind != gcode::MoveKind::Rapid &&
        !(reported_[mi] & kPlungeBit)) {
      const Vec4d d = m.to - m.from;
      const double horiz = std::hypot(d[0], d[1]);
      if (d[2] < 0 && -d[2] > horiz && !cutterFor(m.tool).centreCutting()) {
        reported_[mi] |= kPlungeBit;
        addFinding("plunge_non_centre_cutting", mi, r.at,
                   "plunge with a tool that is not centre cutting");
      }
    }
  }
}

void Simulation::addFinding(const char* kind, uint32_t move, const float* at,
                            const std::string& msg) {
  const size_t n = ++counts_[kind];
  if (n > opts_.maxFindings) return;
  Finding f;
  f.kind = kind;
  f.move = move;
  f.line = moves_[move].line;
  f.at = Vec3d(at[0], at[1], at[2]);
  f.message = msg;
  findings_.push_back(std::move(f));
}

void Simulation::finish() {
  flush();
  processGroup();
  backend_->syncAndCompact();
}

Collisions Simulation::collisions() const {
  Collisions c;
  c.horizonMm = opts_.collisionHorizonMm;
  std::vector<CollisionEvent> ev = events_;
  std::stable_sort(ev.begin(), ev.end(), [](const CollisionEvent& a, const CollisionEvent& b) {
    return a.move < b.move;
  });
  c.events = std::move(ev);
  c.counts = eventCounts_;
  c.perTool = perTool_;
  // Tools that were never near anything still get their entry.
  for (const gcode::Move& m : moves_) {
    if (m.fromUnknown) continue;
    if (m.tool == 0 && tools_.size() > 1 && !tools_.count(0)) continue;
    const std::string tool = tLabel(m.tool);
    if (c.perTool.count(tool)) continue;
    const auto it = tools_.size() == 1 ? tools_.begin() : tools_.find(m.tool);
    if (it == tools_.end()) continue;
    ToolClearance& tc = c.perTool[tool];
    tc.stickout = it->second.length();
    tc.hasHolder = it->second.hasHolder();
  }
  return c;
}

}  // namespace voxcam::simulator
