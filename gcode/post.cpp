#include "gcode/post.h"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <ostream>
#include <sstream>
#include <vector>

#include "core/errors.h"
#include "core/file_io.h"
#include "core/memory.h"
#include "core/parallel.h"
#include "gcode/number_format.h"

namespace voxcam::gcode {

namespace {

constexpr double kMmPerInch = 25.4;
constexpr int kMaxArcRun = 1000;          // points per fitted arc: bounds the O(n²) greedy fit
constexpr double kMaxFitRadius = 5000.0;  // mm: flatter than this is a line, not an arc

// Prints v with `dec` decimals, trailing zeros dropped, never "-0"; Fanuc keeps the point
// (number_format.h: an integer fast path with std::to_chars' digits, which matters for
// million-point programs).
std::string fmtNum(double v, int dec, bool keepPoint) { return formatNumber(v, dec, keepPoint); }

std::string trimNum(double v) { return fmtNum(v, 4, false); }

// Whether two values of an axis (mm, A in degrees) are written as the same text. Compared as
// rounded integers where the number formatter's fast path applies: a million-point finish
// formatted two strings a point just to see that one had not changed.
bool sameAxisText(const PostOptions& o, int axis, double a, double b) {
  if (a == b) return true;
  const bool fanuc = o.dialect == PostDialect::Fanuc;
  if (axis == 3 || !o.inch) return sameNumberText(a, b, o.decimals, fanuc);
  return sameNumberText(a / kMmPerInch, b / kMmPerInch, o.decimals, fanuc);
}

// A word: letter + number (appending avoids GCC 12's false -Wrestrict on "F" + std::string).
std::string word(char letter, const std::string& value) {
  std::string w(1, letter);
  w += value;
  return w;
}

std::string sanitizeComment(std::string s) {
  // A comment cannot nest parentheses or span lines.
  for (char& c : s) {
    if (c == '(') c = '[';
    if (c == ')') c = ']';
    if (c == '\n' || c == '\r') c = ' ';
  }
  return s;
}

void validate(const Toolpath& tp, const PostOptions& o) {
  if (o.decimals < 0 || o.decimals > 9) {
    throw UsageError("post decimals must be in 0..9, got " + std::to_string(o.decimals));
  }
  if (o.arcFitting && !(o.arcTolerance > 0)) {
    throw UsageError("arc fitting tolerance must be > 0");
  }
  if (!std::isfinite(tp.safeZ)) throw InputError("safe Z is not finite", "safeZ");
  for (size_t i = 0; i < tp.operations.size(); ++i) {
    const Operation& op = tp.operations[i];
    const std::string key = "operations[" + std::to_string(i) + "]";
    if (!(op.feed > 0) || !std::isfinite(op.feed))
      throw InputError("feed must be > 0", key + ".feed");
    if (!(op.plungeFeed > 0) || !std::isfinite(op.plungeFeed)) {
      throw InputError("plunge feed must be > 0", key + ".plungeFeed");
    }
    if (op.tool < 0) throw InputError("tool number must be >= 0", key + ".tool");
    // The first non-finite point, on all threads (a million points): each block's first, then
    // the first block's.
    constexpr size_t kBlock = 16384;
    const size_t np = op.points.size(), nb = (np + kBlock - 1) / kBlock;
    std::vector<size_t> bad(nb, np);
    parallelFor(
        int64_t(nb),
        [&](int64_t b) {
          for (size_t k = size_t(b) * kBlock, k1 = std::min(np, k + kBlock); k < k1; ++k)
            if (!op.points[k].p.allFinite()) {
              bad[size_t(b)] = k;
              break;
            }
        },
        2);
    for (size_t k : bad)
      if (k < np)
        throw InputError("point is not finite", key + ".points[" + std::to_string(k) + "]");
  }
}

// One step of the posted program: a motion or a machine-state change. One per point of a
// million-point finish, so it holds only what the text needs (80 B, where a whole Move per item
// made 200 B: 120 MB for 600k points, whose first-touch page faults were half the post's time).
// A motion's start is the previous motion's end (the Builder's position; the origin before the
// first), its tool and spindle those of the last ToolChange and Spindle items before it
// (postedMoves rebuilds the Moves from that).
struct Item {
  enum Type : uint8_t { OpComment, ToolChange, Spindle, Coolant, Motion } type = Motion;
  MoveKind kind = MoveKind::Feed;  // Motion
  uint8_t axes = 0xF;              // Motion: bit i set = the block may name axis i (X, Y, Z, A)
  bool inverseTime = false;        // Motion: G93 (Move::inverseTime)
  bool rotaryOnly = false;         // Motion: turns only A, F is deg/min, not a length
  bool cw = false;                 // Arc: G2
  bool coolant = false;            // Coolant
  int32_t tool = 0;                // ToolChange
  int32_t arc = -1;                // Arc: index into ItemList::arcs
  Vec4d to = Vec4d::Zero();        // Motion: end (Move::to)
  double feed = 0;                 // Motion: Move::feed
  double value = 0;                // Motion: the G93 F word (1/min); Spindle: rpm, signed
  const Operation* op = nullptr;   // OpComment

  bool names(int axis) const { return (axes >> axis) & 1; }
};

static_assert(sizeof(Item) <= 80, "an Item per point: keep it small");

// What an arc item needs beyond an Item (arcs are few: only arc fitting makes them).
struct ArcData {
  Vec4d from = Vec4d::Zero();
  Vec3d center = Vec3d::Zero();  // XY plane; z is the start's
};

// The items in NoInitAllocator's large blocks (huge pages, reused between posts).
struct ItemList {
  std::vector<Item, NoInitAllocator<Item>> items;
  std::vector<ArcData> arcs;
};

constexpr uint8_t kAllAxes = 0xF;
constexpr uint8_t axisBit(int axis) { return uint8_t(1u << axis); }

class Builder {
 public:
  Builder(const Toolpath& tp, const PostOptions& o) : tp_(tp), o_(o) {}

  ItemList build() {
    size_t n = 4;  // about one item per point: no reallocation of a million items
    for (const Operation& op : tp_.operations) n += op.points.size() + 8;
    items_.reserve(n);
    for (const Operation& op : tp_.operations) {
      if (op.points.empty()) continue;
      emitOp(op);
    }
    retract();
    ItemList out;
    out.items = std::move(items_);
    out.arcs = std::move(arcs_);
    return out;
  }

 private:
  bool sameAxisText(int axis, double a, double b) const { return gcode::sameAxisText(o_, axis, a, b); }

  // Whether the block to `t` (restricted to `axes`) would name any word.
  bool changes(const Vec4d& t, uint8_t axes) const {
    for (int i = 0; i < 4; ++i) {
      if (!(axes & axisBit(i))) continue;
      if (!known_[i] || !sameAxisText(i, t[i], pos_[i])) return true;
    }
    return false;
  }

  // Appends a motion from the current position; returns its index (items_ may grow again).
  size_t addMotion(MoveKind kind, Vec4d t, double feed, uint8_t axes = kAllAxes) {
    for (int i = 0; i < 4; ++i) {
      if (!(axes & axisBit(i))) t[i] = pos_[i];
    }
    for (int i = 0; i < 4; ++i) {
      // A word named once is known to the control; unnamed unknown axes stay unknown.
      if (axes & axisBit(i)) known_[i] = true;
    }
    items_.push_back(motionItem(kind, t, feed, axes));
    pos_ = t;
    return items_.size() - 1;
  }

  // A motion item to `t` (its start is the position before it).
  static Item motionItem(MoveKind kind, const Vec4d& t, double feed, uint8_t axes) {
    Item it;
    it.type = Item::Motion;
    it.kind = kind;
    it.to = t;
    it.feed = kind == MoveKind::Rapid ? 0 : feed;
    it.axes = axes;
    return it;
  }

  void retract() {
    Vec4d t = pos_;
    t[2] = tp_.safeZ;
    if (changes(t, axisBit(2))) addMotion(MoveKind::Rapid, t, 0, axisBit(2));
  }

  void feedTo(const Vec4d& t, double feed) {
    if (!changes(t, kAllAxes)) return;
    const Vec4d from = pos_;
    const size_t k = addMotion(MoveKind::Feed, t, feed);
    feedDetails(items_[k], from, feed);
  }

  // What a feed move from `from` adds to its item beyond addMotion's words: G93's F, or a
  // rotary-only rate.
  void feedDetails(Item& it, const Vec4d& from, double feed) const {
    const Vec4d& to = it.to;
    const double dA = to[3] - from[3];
    if (o_.inverseTimeRotary && !sameAxisText(3, to[3], from[3])) {
      // G93: F = 1/T, T = L/feed minutes, L = √(Δx²+Δy²+Δz² + (ΔA_rad·R̄)²) with R̄ the mean
      // distance of the tip from the A axis (the X axis) at start and end; a pure rotation with
      // the tip on the axis uses |ΔA| in degrees (feed read as deg/min, as LinuxCNC does).
      const double dxyz = (to.head<3>() - from.head<3>()).norm();
      const double rbar = 0.5 * (std::hypot(from[1], from[2]) + std::hypot(to[1], to[2]));
      double len = std::hypot(dxyz, degToRad(dA) * rbar);
      if (len < 1e-12) len = std::abs(dA);
      const double minutes = len / feed;
      it.value = 1.0 / minutes;
      it.inverseTime = true;
      // What LinuxCNC turns G93 into: the XYZ length (or |ΔA|) over T.
      it.feed = (dxyz > 1e-12 ? dxyz : std::abs(dA)) / minutes;
    } else if (dA != 0 && (to.head<3>() - from.head<3>()).norm() <= 1e-12) {
      // G94 and only A turns: controllers read F as deg/min whatever G20/G21 say. Keep the
      // surface speed at the tip's distance R from the A axis: deg/min = feed / (R·π/180);
      // with the tip on the axis the feed number is taken as deg/min.
      const double r = std::hypot(from[1], from[2]);
      it.rotaryOnly = true;
      it.feed = r > 1e-9 ? feed / (degToRad(1.0) * r) : feed;
    }
  }

  // Longest run of Feed points from `i` that fits an XY arc at the current Z and A; 0 if none.
  // On success sets centre and sense.
  int fitArc(const Operation& op, size_t i, Vec2d& centre, bool& cw) const {
    const double tol = o_.arcTolerance;
    int best = 0;
    Vec2d bestC;
    bool bestCw = false;
    const Vec4d p0 = pos_;
    for (size_t j = i + 2; j < op.points.size() && j - i < kMaxArcRun; ++j) {
      const ToolpathPoint& q = op.points[j];
      if (q.kind != PointKind::Feed || std::abs(q.p[2] - p0[2]) > 1e-9 ||
          std::abs(q.p[3] - p0[3]) > 1e-9)
        break;
      bool okZ = true;
      for (size_t k = i; k < j; ++k) {
        const ToolpathPoint& w = op.points[k];
        if (w.kind != PointKind::Feed || std::abs(w.p[2] - p0[2]) > 1e-9 ||
            std::abs(w.p[3] - p0[3]) > 1e-9)
          okZ = false;
      }
      if (!okZ) break;
      // Circle through the start, the middle point and the last point.
      const Vec2d a = p0.head<2>(), b = op.points[i + (j - i) / 2].p.head<2>(), c = q.p.head<2>();
      const double d =
          2 * (a.x() * (b.y() - c.y()) + b.x() * (c.y() - a.y()) + c.x() * (a.y() - b.y()));
      if (std::abs(d) < 1e-12) break;
      const double a2 = a.squaredNorm(), b2 = b.squaredNorm(), c2 = c.squaredNorm();
      const Vec2d ctr((a2 * (b.y() - c.y()) + b2 * (c.y() - a.y()) + c2 * (a.y() - b.y())) / d,
                      (a2 * (c.x() - b.x()) + b2 * (a.x() - c.x()) + c2 * (b.x() - a.x())) / d);
      const double r = (a - ctr).norm();
      if (r > kMaxFitRadius || r < tol) break;
      bool ok = true;
      double sign = 0, total = 0, prevDev = 0;
      Vec2d prev = a;
      for (size_t k = i; k <= j && ok; ++k) {
        const Vec2d cur = op.points[k].p.head<2>();
        const double dev = std::abs((cur - ctr).norm() - r);
        const Vec2d u = prev - ctr, v = cur - ctr;
        const double step = std::atan2(u.x() * v.y() - u.y() * v.x(), u.dot(v));
        const double s = step > 0 ? 1.0 : -1.0;
        if (dev > tol || std::abs(step) < 1e-12 || (sign != 0 && s != sign) ||
            std::abs(step) > kPi / 2) {
          ok = false;
          break;
        }
        sign = s;
        total += std::abs(step);
        // The arc between two points bulges r(1 − cos(Δθ/2)) off their chord.
        const double sagitta = r * (1 - std::cos(0.5 * step));
        if (sagitta + std::max(dev, prevDev) > tol) ok = false;
        prev = cur;
        prevDev = dev;
      }
      if (!ok || total > 2 * kPi - 0.01) break;
      best = static_cast<int>(j - i + 1);
      bestC = ctr;
      bestCw = sign < 0;
    }
    if (best) {
      centre = bestC;
      cw = bestCw;
    }
    return best;
  }

  void emitOp(const Operation& op) {
    Item c;
    c.type = Item::OpComment;
    c.op = &op;
    items_.push_back(c);
    retract();
    if (op.tool != tool_ || !toolKnown_) {
      if (spindle_ != 0) setSpindle(0, op);
      if (coolant_) setCoolant(false, op);
      Item t;
      t.type = Item::ToolChange;
      t.op = &op;
      t.tool = op.tool;
      items_.push_back(t);
      tool_ = op.tool;
      toolKnown_ = true;
    }
    if (spindle_ != op.spindle) setSpindle(op.spindle, op);
    if (coolant_ != op.coolant) setCoolant(op.coolant, op);

    const ToolpathPoint& first = op.points.front();
    // Enter at the safe height: XY (and A) first, then down.
    addMotionIf(MoveKind::Rapid, first.p, 0, kAllAxes & ~axisBit(2));
    if (!o_.arcFitting && known_[0] && known_[1] && known_[2] && known_[3] && !o_.serialBuild) {
      emitPointsInParallel(op);
      retract();
      return;
    }
    for (size_t i = 0; i < op.points.size(); ++i) {
      const ToolpathPoint& pt = op.points[i];
      switch (pt.kind) {
        case PointKind::Rapid:
          addMotionIf(MoveKind::Rapid, pt.p, 0, kAllAxes);
          break;
        case PointKind::Plunge:
          feedTo(pt.p, op.plungeFeed);
          break;
        case PointKind::Feed: {
          Vec2d ctr;
          bool cw = false;
          const int run = o_.arcFitting ? fitArc(op, i, ctr, cw) : 0;
          if (run >= 3) {
            const Vec4d end = op.points[i + run - 1].p;
            ArcData a;
            a.from = pos_;
            a.center = Vec3d(ctr.x(), ctr.y(), pos_[2]);
            Item& it = items_[addMotion(MoveKind::Arc, end, op.feed)];
            it.cw = cw;
            it.arc = int32_t(arcs_.size());
            arcs_.push_back(a);
            i += run - 1;
          } else {
            feedTo(pt.p, op.feed);
          }
          break;
        }
      }
    }
    retract();
  }

  // The point loop of emitOp without arc fitting, every axis known: each point names all axes,
  // so it is written exactly when some axis's text differs from the last written point's. Text
  // equality is an equivalence, and a skipped point has the last written point's texts, so that
  // is when its text differs from the point just before it: decided for all points at once. The
  // items (each from the last written point) are then made on all threads.
  void emitPointsInParallel(const Operation& op) {
    const size_t n = op.points.size();
    const Vec4d start = pos_;
    std::vector<uint8_t> emit(n);
    parallelFor(int64_t(n), [&](int64_t kk) {
      const size_t k = size_t(kk);
      const Vec4d& t = op.points[k].p;
      const Vec4d& prev = k ? op.points[k - 1].p : start;
      bool any = false;
      for (int i = 0; i < 4 && !any; ++i) any = !sameAxisText(i, t[i], prev[i]);
      emit[k] = any;
    }, 8192);
    // The emitted points' indices, in order: counted per block, then written at each block's
    // offset (both on all threads).
    constexpr size_t kBlock = 8192;
    const size_t nBlocks = (n + kBlock - 1) / kBlock;
    std::vector<size_t> at(nBlocks + 1, 0);
    parallelFor(
        int64_t(nBlocks),
        [&](int64_t b) {
          size_t c = 0;
          for (size_t k = size_t(b) * kBlock, k1 = std::min(n, k + kBlock); k < k1; ++k)
            c += emit[k];
          at[size_t(b) + 1] = c;
        },
        2);
    for (size_t b = 0; b < nBlocks; ++b) at[b + 1] += at[b];
    std::vector<size_t, NoInitAllocator<size_t>> idx(at[nBlocks]);  // every entry written below
    parallelFor(
        int64_t(nBlocks),
        [&](int64_t b) {
          size_t w = at[size_t(b)];
          for (size_t k = size_t(b) * kBlock, k1 = std::min(n, k + kBlock); k < k1; ++k)
            if (emit[k]) idx[w++] = k;
        },
        2);
    if (idx.empty()) return;
    const size_t base = items_.size();
    items_.resize(base + idx.size());  // unconstructed (NoInitAllocator): each written below
    parallelFor(int64_t(idx.size()), [&](int64_t jj) {
      const size_t j = size_t(jj);
      const ToolpathPoint& pt = op.points[idx[j]];
      const bool rapid = pt.kind == PointKind::Rapid;
      const double feed = pt.kind == PointKind::Plunge ? op.plungeFeed : op.feed;
      Item& it = *::new (static_cast<void*>(&items_[base + j])) Item(
          motionItem(rapid ? MoveKind::Rapid : MoveKind::Feed, pt.p, feed, kAllAxes));
      if (!rapid) feedDetails(it, j ? op.points[idx[j - 1]].p : start, feed);
    }, 8192);
    pos_ = op.points[idx.back()].p;
  }

  void addMotionIf(MoveKind k, const Vec4d& t, double feed, uint8_t axes) {
    if (changes(t, axes)) addMotion(k, t, feed, axes);
  }

  void setSpindle(double s, const Operation& op) {
    Item it;
    it.type = Item::Spindle;
    it.op = &op;
    it.value = s;
    items_.push_back(it);
    spindle_ = s;
  }
  void setCoolant(bool on, const Operation& op) {
    Item it;
    it.type = Item::Coolant;
    it.op = &op;
    it.coolant = on;
    items_.push_back(it);
    coolant_ = on;
  }

  const Toolpath& tp_;
  const PostOptions& o_;
  std::vector<Item, NoInitAllocator<Item>> items_;
  std::vector<ArcData> arcs_;
  Vec4d pos_ = Vec4d::Zero();
  // X, Y, Z unknown at start (a real machine is wherever it is); A assumed at 0.
  std::array<bool, 4> known_{false, false, false, true};
  int tool_ = 0;
  bool toolKnown_ = false;
  double spindle_ = 0;
  bool coolant_ = false;
};

// Writes the items as text. Each motion block names only the words that changed, so a block's
// text depends on the machine state the blocks before it left (the last text of each axis, the
// modal motion and feed words, G93/G94). That state after item j is a function of the last items
// before j that set it, so the items are cut into chunks written in parallel, each starting from
// the state found by looking back from its first item (State::before); the chunks' texts are
// joined in order, byte-identical to writing them in one pass.
class Writer {
 public:
  // Items per parallel chunk of n items (the last may be shorter): 16384, fewer (down to 2048) so
  // that each thread gets at least 4 (600k items made 37 chunks for 16 threads: 3 rounds where
  // 2.3 were the share); PostOptions::chunkItems overrides it, so the tests can cut small
  // programs into many chunks.
  static size_t chunkItems(size_t n, size_t given) {
    if (given > 0) return given;
    return std::clamp<size_t>(n / (4 * size_t(cpuThreads())), 2048, 16384);
  }

  Writer(const Toolpath& tp, const PostOptions& o) : tp_(tp), o_(o) {}

  // The program's text in order: head, the chunks' texts, tail.
  struct Text {
    std::string head, tail;
    std::vector<std::string> body;
  };

  void write(const ItemList& items, std::ostream& out) const {
    const Text t = text(items);
    out.write(t.head.data(), std::streamsize(t.head.size()));
    for (const std::string& b : t.body) out.write(b.data(), std::streamsize(b.size()));
    out.write(t.tail.data(), std::streamsize(t.tail.size()));
  }

  Text text(const ItemList& list) const {
    const auto& items = list.items;
    Text result;
    {
      std::ostringstream h;
      header(h);
      result.head = std::move(h).str();
    }
    std::vector<std::string>& text = result.body;
    const size_t kChunk = chunkItems(items.size(), o_.chunkItems);
    const size_t n = items.size(), nChunks = (n + kChunk - 1) / kChunk;
    text.resize(nChunks);
    std::vector<State> endState(nChunks);
    // Tool changes before each chunk (grbl's pause before every change but the first).
    std::vector<int> changesBefore(nChunks + 1, 0);
    parallelFor(
        int64_t(nChunks),
        [&](int64_t c) {
          int k = 0;
          for (size_t i = size_t(c) * kChunk; i < std::min(n, size_t(c + 1) * kChunk); ++i)
            k += items[i].type == Item::ToolChange;
          changesBefore[size_t(c) + 1] = k;
        },
        1);
    for (size_t c = 0; c < nChunks; ++c) changesBefore[c + 1] += changesBefore[c];
    std::exception_ptr err;
    std::mutex errMu;
#pragma omp parallel for schedule(dynamic, 1) if (nChunks > 1)
    for (int64_t c = 0; c < int64_t(nChunks); ++c) {
      try {
        const size_t c0 = size_t(c) * kChunk, c1 = std::min(n, c0 + kChunk);
        State st = before(list, c0);
        st.toolChanges = changesBefore[size_t(c)];
        std::string& out = text[size_t(c)];
        out.reserve((c1 - c0) * 24);
        for (size_t i = c0; i < c1; ++i) item(list, i, st, out);
        endState[size_t(c)] = std::move(st);
      } catch (...) {
        std::lock_guard<std::mutex> lock(errMu);
        if (!err) err = std::current_exception();
      }
    }
    if (err) std::rethrow_exception(err);
    std::ostringstream f;
    footer(f, nChunks ? endState.back().g93 : false);
    result.tail = std::move(f).str();
    return result;
  }

 private:
  // What the blocks written so far leave behind.
  struct State {
    std::array<std::string, 4> last;  // the text of each axis's last value
    std::array<double, 4> lastV{};    // the value last[i] was formatted from
    std::array<bool, 4> lastSet{false, false, false, false};
    std::string lastF;
    // The (rotaryOnly, feed) that lastF was formatted from, for a G94 feed: the next block with
    // the same inputs has the same F text, so it need not be formatted to find that out.
    bool lastFCached = false, lastFRotary = false;
    double lastFFeed = 0;
    int motion = -1;
    bool g93 = false;
    int toolChanges = 0;
  };

  bool fanuc() const { return o_.dialect == PostDialect::Fanuc; }
  double toUnits(double mm) const { return o_.inch ? mm / kMmPerInch : mm; }
  std::string fmtAxis(int axis, double v) const {
    return fmtNum(axis == 3 ? v : toUnits(v), o_.decimals, fanuc());
  }
  static int modeOf(const Item& m) {
    return m.kind == MoveKind::Rapid ? 0 : m.kind == MoveKind::Feed ? 1 : (m.cw ? 2 : 3);
  }

  // Sets st.lastF to `f`, the F word of `it`.
  static void setLastF(State& st, const Item& it, std::string f) {
    st.lastF = std::move(f);
    st.lastFCached = !it.inverseTime;
    st.lastFRotary = it.rotaryOnly;
    st.lastFFeed = it.feed;
  }
  static void clearLastF(State& st) {
    st.lastF.clear();
    st.lastFCached = false;
  }

  // The state before item c0: each axis's text from the last motion before it that may name the
  // axis (motion() formats every such value and keeps it, whether or not the word is written),
  // the motion mode of the last motion, G93 and the F word of the last feed motion.
  State before(const ItemList& list, size_t c0) const {
    const auto& items = list.items;
    State st;
    st.last[3] = fmtAxis(3, 0.0);  // A is 0 until named: a first A 0 is not written
    std::array<bool, 4> found{false, false, false, false};
    bool foundMotion = false, foundFeed = false;
    for (size_t j = c0; j-- > 0;) {
      const Item& it = items[j];
      if (it.type != Item::Motion) continue;
      if (!foundMotion) {
        st.motion = modeOf(it);
        foundMotion = true;
      }
      if (!foundFeed && it.kind != MoveKind::Rapid) {
        st.g93 = it.inverseTime;
        setLastF(st, it, feedWord(it));
        foundFeed = true;
      }
      bool all = foundMotion && foundFeed;
      for (int i = 0; i < 4; ++i) {
        if (!found[size_t(i)] && it.names(i)) {
          st.last[size_t(i)] = fmtAxis(i, it.to[i]);
          st.lastV[size_t(i)] = it.to[i];
          st.lastSet[size_t(i)] = true;
          found[size_t(i)] = true;
        }
        all = all && found[size_t(i)];
      }
      if (all) break;
    }
    return st;
  }

  void item(const ItemList& list, size_t i, State& st, std::string& out) const {
    const Item& it = list.items[i];
    switch (it.type) {
      case Item::OpComment:
        // Appended piecewise here and below: GCC 12 misfires -Wrestrict on `"(" + std::string&&`
        // (PR 105329); appending also builds no temporaries.
        out += '(';
        out += sanitizeComment(it.op->name.empty() ? "operation" : it.op->name);
        out += ")\n";
        break;
      case Item::ToolChange:
        toolChange(it, st, out);
        break;
      case Item::Spindle:
        if (it.value == 0) {
          out += "M5\n";
        } else {
          out += 'S';
          out += fmtNum(std::abs(it.value), 0, false);
          out += it.value > 0 ? " M3\n" : " M4\n";
        }
        break;
      case Item::Coolant:
        out += it.coolant ? "M8\n" : "M9\n";
        break;
      case Item::Motion:
        motion(list, it, st, out);
        break;
    }
  }

  void header(std::ostream& out_) const {
    if (fanuc()) {
      out_ << "%\n";
      const std::string& n = o_.programName;
      const bool digits =
          !n.empty() && n.size() <= 5 && n.find_first_not_of("0123456789") == std::string::npos;
      out_ << "O" << (digits ? n : std::string("1000"));
      if (!digits && !n.empty()) out_ << " (" << sanitizeComment(n) << ")";
      out_ << "\n";
    } else if (!o_.programName.empty()) {
      out_ << "(" << sanitizeComment(o_.programName) << ")\n";
    }
    std::map<int, std::string> tools;
    for (const Operation& op : tp_.operations) {
      if (!op.points.empty()) tools.emplace(op.tool, op.toolSpec);
    }
    for (const auto& [n, spec] : tools)
      out_ << "(" << sanitizeComment(toolHeaderComment(n, spec)) << ")\n";
    for (const auto& [n, spec] : tools) {
      if (!spec.empty()) out_ << "(voxcam tool T" << n << " " << sanitizeComment(spec) << ")\n";
    }
    out_ << (o_.inch ? "G20\n" : "G21\n");
    out_ << "G90 G94 G17 G40 G49 G80\n";
  }

  void footer(std::ostream& out_, bool g93) const {
    if (g93) out_ << "G94\n";  // leave the control in its power-on feed mode
    out_ << "M5\nM9\n";
    out_ << (fanuc() ? "M30\n%\n" : "M30\n");
  }

  void toolChange(const Item& it, State& st, std::string& out) const {
    char buf[64];
    switch (o_.dialect) {
      case PostDialect::LinuxCNC:
        std::snprintf(buf, sizeof buf, "T%d M6\nG43 H%d\n", it.tool, it.tool);
        out += buf;
        break;
      case PostDialect::Fanuc:
        std::snprintf(buf, sizeof buf, "T%02d M06\nG43 H%02d\n", it.tool, it.tool);
        out += buf;
        break;
      case PostDialect::Grbl:
        // grbl 1.1 rejects M6 and has no tool table: pause for a manual change after the first.
        if (st.toolChanges > 0) {
          std::snprintf(buf, sizeof buf, "M0 (change to T%d)\n", it.tool);
          out += buf;
        }
        std::snprintf(buf, sizeof buf, "T%d\n", it.tool);
        out += buf;
        break;
    }
    ++st.toolChanges;
  }

  std::string feedWord(const Item& it) const {
    if (it.inverseTime) {
      // Enough significant digits that the time survives rounding.
      const double f = it.value;
      int dec = std::max(o_.decimals, 6 - static_cast<int>(std::floor(std::log10(f))));
      dec = std::clamp(dec, 0, 9);
      return word('F', fmtNum(f, dec, fanuc()));
    }
    return word('F', fmtNum(it.rotaryOnly ? it.feed : toUnits(it.feed), o_.decimals, fanuc()));
  }

  // Appends the block of a motion item, words straight into `out` (a line string and a string
  // per word cost more than their formatting on a million-point finish).
  void motion(const ItemList& list, const Item& it, State& st, std::string& out) const {
    const size_t at = out.size();
    if (it.kind != MoveKind::Rapid) {
      if (it.inverseTime && !st.g93) {
        out += "G93 ";
        st.g93 = true;
        clearLastF(st);
      } else if (!it.inverseTime && st.g93) {
        out += "G94 ";
        st.g93 = false;
        clearLastF(st);  // the G93 number is not a rate: state F again
      }
    }
    const int mode = modeOf(it);
    if (mode != st.motion) {
      out += 'G';
      out += char('0' + mode);
      out += ' ';
      st.motion = mode;
    }
    static const char kAxis[4] = {'X', 'Y', 'Z', 'A'};
    for (int i = 0; i < 4; ++i) {
      if (!it.names(i)) continue;
      if (st.lastSet[size_t(i)] && gcode::sameAxisText(o_, i, it.to[i], st.lastV[size_t(i)])) {
        st.lastV[size_t(i)] = it.to[i];  // last[i] is its text too
        continue;
      }
      std::string w = fmtAxis(i, it.to[i]);
      st.lastV[size_t(i)] = it.to[i];
      st.lastSet[size_t(i)] = true;
      if (w != st.last[size_t(i)]) {
        out += kAxis[i];
        out += w;
        out += ' ';
        st.last[size_t(i)] = std::move(w);
      }
    }
    if (it.kind == MoveKind::Arc) {
      const ArcData& arc = list.arcs[size_t(it.arc)];
      // The control sees the rounded start and end: move the centre onto their perpendicular
      // bisector so both radii agree up to the rounding of I and J (controls reject arcs whose
      // start and end radii differ by more than ~0.002 mm).
      const double q = std::pow(10.0, o_.decimals);
      auto rnd = [&](double mm) { return std::round(toUnits(mm) * q) / q; };
      const Vec2d s(rnd(arc.from.x()), rnd(arc.from.y())), e(rnd(it.to.x()), rnd(it.to.y()));
      Vec2d c(toUnits(arc.center.x()), toUnits(arc.center.y()));
      const Vec2d d = e - s;
      if (d.norm() > 0) {
        const Vec2d mid = 0.5 * (s + e), n = Vec2d(-d.y(), d.x()) / d.norm();
        c = mid + n * (c - mid).dot(n);
      }
      out += 'I';
      out += fmtNum(c.x() - s.x(), o_.decimals, fanuc());
      out += " J";
      out += fmtNum(c.y() - s.y(), o_.decimals, fanuc());
      out += ' ';
    }
    if (it.kind != MoveKind::Rapid) {
      // A G94 block with the inputs of the last F word has its text; G93 states F every block.
      const bool same = !it.inverseTime && st.lastFCached && st.lastFRotary == it.rotaryOnly &&
                        st.lastFFeed == it.feed;
      if (!same) {
        std::string f = feedWord(it);
        if (f != st.lastF || it.inverseTime) {
          out += f;
          out += ' ';
        }
        setLastF(st, it, std::move(f));
      }
    }
    if (out.size() > at && out.back() == ' ') out.pop_back();
    out += '\n';
  }

  const Toolpath& tp_;
  const PostOptions& o_;
};

}  // namespace

std::string toolHeaderComment(int tool, const std::string& toolSpec) {
  std::string spec = toolSpec;
  if (const size_t at = spec.find(":@"); at != std::string::npos) spec = spec.substr(0, at);
  std::vector<std::string> f;
  std::stringstream ss(spec);
  for (std::string s; std::getline(ss, s, ':');) f.push_back(s);
  auto num = [&](size_t i, double& v) {
    if (i >= f.size()) return false;
    try {
      size_t used = 0;
      v = std::stod(f[i], &used);
      return used == f[i].size() && std::isfinite(v);
    } catch (const std::exception&) {
      return false;
    }
  };
  const std::string t = word('T', std::to_string(tool)) + " ";
  double d = 0, x = 0, y = 0;
  if (!f.empty() && num(1, d)) {
    const std::string& k = f[0];
    if (k == "flat" && f.size() == 2) return t + "D=" + trimNum(d) + " CR=0 - FLAT END MILL";
    if (k == "ball" && f.size() == 2)
      return t + "D=" + trimNum(d) + " CR=" + trimNum(d / 2) + " - BALL END MILL";
    if (k == "bull" && f.size() == 3 && num(2, x)) {
      return t + "D=" + trimNum(d) + " CR=" + trimNum(x) + " - BULL NOSE END MILL";
    }
    // Fusion's TAPER of a chamfer mill is the half angle (from the axis); of a drill, the tip
    // angle.
    if (k == "vee" && f.size() == 3 && num(2, x)) {
      return t + "D=" + trimNum(d) + " CR=0 TAPER=" + trimNum(x / 2) + "deg - CHAMFER MILL";
    }
    if (k == "drill" && (f.size() == 2 || (f.size() == 3 && num(2, x)))) {
      return t + "D=" + trimNum(d) + " CR=0 TAPER=" + trimNum(f.size() == 3 ? x : 118.0) +
             "deg - DRILL";
    }
    if (k == "taper" && f.size() == 4 && num(2, x) && num(3, y)) {
      return t + "D=" + trimNum(d) + " CR=0 TAPER=" + trimNum(y / 2) + "deg - TAPERED MILL";
    }
  }
  return t + (toolSpec.empty() ? std::string("- UNKNOWN TOOL") : "- " + toolSpec);
}

MoveList postedMoves(const Toolpath& tp, const PostOptions& opts) {
  validate(tp, opts);
  MoveList out;
  const ItemList list = Builder(tp, opts).build();
  out.reserve(list.items.size());
  // Each motion starts where the one before ended (the origin first) with the tool and spindle
  // the items before it set (Item).
  Vec4d pos = Vec4d::Zero();
  int tool = 0;
  double spindle = 0;
  for (const Item& it : list.items) {
    switch (it.type) {
      case Item::ToolChange:
        tool = it.tool;
        break;
      case Item::Spindle:
        spindle = it.value;
        break;
      case Item::Motion: {
        Move m;
        m.kind = it.kind;
        m.from = pos;
        m.to = it.to;
        m.feed = it.feed;
        m.inverseTime = it.inverseTime;
        m.tool = tool;
        m.spindle = spindle;
        if (it.kind == MoveKind::Arc) {
          m.center = list.arcs[size_t(it.arc)].center;
          m.plane = Plane::XY;
          m.cw = it.cw;
        }
        out.push_back(m);
        pos = it.to;
        break;
      }
      default:
        break;
    }
  }
  return out;
}

void writeProgram(const Toolpath& tp, const PostOptions& opts, std::ostream& out) {
  validate(tp, opts);
  const ItemList items = Builder(tp, opts).build();
  Writer(tp, opts).write(items, out);
}

std::string programText(const Toolpath& tp, const PostOptions& opts) {
  validate(tp, opts);
  const ItemList items = Builder(tp, opts).build();
  const Writer::Text t = Writer(tp, opts).text(items);
  // One string of the exact size, the pieces copied in at their offsets on all threads (a
  // stream into memory grew by doubling, copying the text again each time, on one thread).
  std::vector<size_t> at(t.body.size() + 1, t.head.size());
  for (size_t c = 0; c < t.body.size(); ++c) at[c + 1] = at[c] + t.body[c].size();
  std::string out(at.back() + t.tail.size(), '\0');
  std::memcpy(out.data(), t.head.data(), t.head.size());
  parallelFor(int64_t(t.body.size()), [&](int64_t c) {
    std::memcpy(out.data() + at[size_t(c)], t.body[size_t(c)].data(), t.body[size_t(c)].size());
  }, 2);
  std::memcpy(out.data() + at.back(), t.tail.data(), t.tail.size());
  return out;
}

void writeProgramFile(const Toolpath& tp, const PostOptions& opts, const std::string& path) {
  writeFileAtomic(
      path, [&](std::ostream& f) { writeProgram(tp, opts, f); }, "program");
}

}  // namespace voxcam::gcode
