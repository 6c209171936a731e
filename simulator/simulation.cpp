#include "simulator/simulation.h"

#include <cmath>
#include <cstdio>

#include "core/errors.h"
#include "core/progress.h"

namespace voxcam::simulator {

namespace {
constexpr uint8_t kRapidBit = 1, kShankBit = 2, kPlungeBit = 4;
constexpr size_t kProgressMoves = 20000;  // shorter runs stay silent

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
  }
  backend_ = makeRemoval(opts.backend, stock_, shapes_);
  if (opts_.batchPrimitives == 0) opts_.batchPrimitives = backend_->preferredBatch();
  ctx_.voxel = stock.spec().voxel;
  ctx_.materialRadius = stock.materialRadius();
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
  if (shapes_.size() == 1) return 0;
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

void Simulation::cutFrom(size_t first) {
  const size_t count = moves_.size() - first;
  reported_.resize(moves_.size(), 0);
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
    if (m.tool == 0 && shapes_.size() > 1 && !shapeOf_.count(0)) continue;
    const uint32_t t = toolIndex(m.tool, m.line);
    appendPrimitives(m, uint32_t(i), t, shapes_[t], ctx_, pending_);
    if (pending_.size() >= opts_.batchPrimitives) {
      flush();
      if (progress) {
        progress->tick(i + 1 - first - ticked);
        ticked = i + 1 - first;
      }
    }
  }
  flush();
  if (progress) progress->set(count);
}

void Simulation::flush() {
  if (pending_.empty()) return;
  results_.resize(pending_.size());
  backend_->apply(pending_.data(), pending_.size(), results_.data());
  if (cancelRequested()) throw CancelledError();
  primitives_ += pending_.size();
  for (size_t p = 0; p < pending_.size(); ++p) {
    const PrimResult& r = results_[p];
    if (!r.flags) continue;
    const uint32_t mi = pending_[p].move;
    const gcode::Move& m = moves_[mi];
    if ((r.flags & detail::kFlagChanged) && m.kind == gcode::MoveKind::Rapid &&
        !(reported_[mi] & kRapidBit)) {
      reported_[mi] |= kRapidBit;
      addFinding("rapid_in_stock", mi, r.at,
                 "rapid move cuts material at " + fmtPoint(r.at));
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
  pending_.clear();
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
  backend_->syncAndCompact();
}

}  // namespace voxcam::simulator
