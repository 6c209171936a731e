// RS-274/NGC interpreter: modal state machine with LinuxCNC semantics (order of execution
// within a block as in the LinuxCNC manual "G-code order of execution"; canned cycles as in
// LinuxCNC's interp_cycles.cc; arcs as in interp_arc.cc). Internal state is in mm, machine frame
// (work offsets applied), which is the frame of INTERFACES.md since all offsets start at zero.
#include "gcode/interpreter.h"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <unordered_map>
#include <unordered_set>

#include "core/errors.h"
#include "core/progress.h"
#include "gcode/expression.h"
#include "gcode/lexer.h"
#include "gcode/parser.h"
#include "gcode/cutter_comp.h"
#include "gcode/stock_header.h"
#include "gcode/tool_header.h"

namespace voxcam::gcode {
namespace {

constexpr double kMmPerInch = 25.4;
constexpr double kG83RapidDeltaMm = 0.010 * kMmPerInch;  // LinuxCNC G83_RAPID_DELTA (0.010 in)
constexpr double kRadiusTolInch = 0.00005;                // LinuxCNC RADIUS_TOLERANCE_INCH
constexpr double kCenterArcTolInch = 2 * 0.001 * 1.4142135623730951;
constexpr double kCenterArcTolMm = 2 * 0.01 * 1.4142135623730951;
constexpr double kSpiralRelTol = 0.001;
constexpr int kNumParams = 5603;
constexpr int kMaxCallDepth = 30;
// Robustness limits (issue 10). A word beyond kMaxWordValue is a broken program, and the integer
// conversions of T, H, L, P need values in int range; a coordinate beyond kMaxCoordMm (1 km) is
// no machine's; loops are capped (InterpreterOptions::maxLoopIterations) so that an endless
// o-word loop ends with an error, not a hang.
constexpr double kMaxWordValue = 1e9;
constexpr double kMaxCoordMm = 1e6;
constexpr double kMaxPecks = 1e6;
constexpr size_t kMaxLineBytes = size_t(16) << 20;

struct Pos {
  uint64_t offset = 0;
  int line = 1;
};

// Buffered line reader over a seekable istream: lines are views into a reused buffer.
class LineReader {
 public:
  LineReader(std::istream& in, const std::string& file) : in_(in), file_(file), buf_(1 << 16) {}  // grows by doubling for longer lines

  // Next line (without '\n'; a '\r' before it stays and the lexer ignores it).
  bool next(std::string_view& line, int& lineNo, Pos& start) {
    for (;;) {
      const char* b = buf_.data() + begin_;
      const char* nl = static_cast<const char*>(std::memchr(b, '\n', end_ - begin_));
      if (nl) {
        start = Pos{base_ + begin_, line_};
        line = std::string_view(b, size_t(nl - b));
        begin_ = size_t(nl - buf_.data()) + 1;
        lineNo = line_++;
        return true;
      }
      if (eof_) {
        if (begin_ == end_) return false;
        start = Pos{base_ + begin_, line_};
        line = std::string_view(b, end_ - begin_);
        begin_ = end_;
        lineNo = line_++;
        return true;
      }
      fill();
    }
  }
  Pos tell() const { return Pos{base_ + begin_, line_}; }
  void seek(const Pos& p) {
    if (p.offset >= base_ && p.offset <= base_ + end_) {
      begin_ = size_t(p.offset - base_);
      line_ = p.line;
      return;
    }
    in_.clear();
    in_.seekg(std::streamoff(p.offset));
    if (!in_) throw InputError("cannot seek in the program (O-word loops need a seekable file)");
    base_ = p.offset;
    begin_ = end_ = 0;
    eof_ = false;
    line_ = p.line;
  }

 private:
  void fill() {
    if (begin_ > 0) {
      std::memmove(buf_.data(), buf_.data() + begin_, end_ - begin_);
      base_ += begin_;
      end_ -= begin_;
      begin_ = 0;
    }
    if (end_ == buf_.size()) {  // a line longer than the buffer
      // Bounded, so a file without line breaks (binary, a minified dump) cannot take all memory.
      if (buf_.size() >= kMaxLineBytes)
        throw InputError("line longer than " + std::to_string(kMaxLineBytes >> 20) +
                             " MiB: not a G-code program?",
                         SourceLocation{file_, line_, 0});
      buf_.resize(buf_.size() * 2);
    }
    in_.read(buf_.data() + end_, std::streamsize(buf_.size() - end_));
    std::streamsize got = in_.gcount();
    end_ += size_t(got);
    if (got == 0 || in_.eof()) eof_ = true;
  }

  std::istream& in_;
  const std::string& file_;
  std::vector<char> buf_;
  size_t begin_ = 0, end_ = 0;
  uint64_t base_ = 0;
  int line_ = 1;
  bool eof_ = false;
};

enum class CtrlKind { If, While, Do, Repeat };
struct Ctrl {
  CtrlKind kind;
  std::string label;
  Pos pos;        // While/Do: the line itself; Repeat: the line after
  int count = 0;  // Repeat: iterations left
  bool taken = false;  // If: a branch was taken
};

struct Frame {
  std::array<double, 30> saved{};
  std::unordered_map<std::string, double> locals;
  Pos returnPos;
  size_t ctrlDepth = 0;
  size_t fileDepth = 0;  // subroutine files open at the call
};

// Plane axis indices: first, second (in-plane), normal.
struct PlaneAxes {
  int a, b, n;
};
PlaneAxes planeAxes(Plane p) {
  switch (p) {
    case Plane::XY: return {0, 1, 2};
    case Plane::ZX: return {2, 0, 1};
    case Plane::YZ: return {1, 2, 0};
  }
  return {0, 1, 2};
}

}  // namespace

struct Interpreter::Impl : ParameterSource {
  InterpreterOptions opts;
  std::map<int, ToolDef> headerTools;
  std::vector<ToolDef> pendingHeader;
  bool unitsResolved = false;
  std::vector<Diagnostic> warnings;
  size_t linesRead = 0;

  // Per-run
  std::string file;
  LineReader* reader = nullptr;
  MoveSink* sink = nullptr;
  Lexer lexer;
  LexedLine lexed;
  StockComment stockComment;  // stock described by header comments (stock_header.h)
  Parser parser;
  Block block;

  // Modal state
  double toMm = 1.0;
  bool inch = false;
  bool absolute = true;
  bool arcAbsolute = false;
  Plane plane = Plane::XY;
  int motion = 800;            // x10; 800 = G80 (none)
  int motionBeforeCycle = 0;   // Fanuc: restored by G80
  bool inverseTime = false;
  double feed = 0;             // mm/min
  double feedProgrammed = 0;   // F as written: deg/min for moves that turn only rotary axes
  double inverseF = 0;         // G93 F of this block
  double spindleRpm = 0;
  int spindleDir = 0;
  int selectedTool = 0;
  int tool = 0;
  double tlo = 0;
  int coordSys = 1;
  bool retractOldZ = false;    // G98; default G99 (R plane)
  Vec4d pos = Vec4d::Zero();   // machine frame, mm / deg (LinuxCNC current: after G40 the
                               // programmed point, while the tool stays where it was)
  Vec4d machine = Vec4d::Zero();  // where the tool is: the end of the last move sent
  Vec2d bc = Vec2d::Zero();       // B and C, machine frame, degrees
  Vec2d machineBC = Vec2d::Zero();
  Vec2d bcTarget = Vec2d::Zero();  // B and C at the end of the motion being generated
  bool firstMotion = true;     // no motion generated yet
  bool firstSent = true;       // no motion sent yet (compensation holds moves back)
  CutterComp comp{file};
  std::vector<CutterComp::Out> compOut;
  bool arcNotAllowed = false;  // the move after G40 must be straight (LinuxCNC)
  bool ended = false;
  int percentCount = 0;
  // Canned cycle memory (program units, raw)
  double cycleR = 0, cycleCC = 0, cycleQ = 0, cycleP = 0;
  // The initial level of a series of canned cycles (LinuxCNC cycle_il): the normal-axis
  // position when the first cycle of the series started; a motion that is not a cycle ends
  // the series. G98 retracts to it, whatever cycles and retract modes came between.
  double cycleIl = 0;
  bool cycleIlValid = false;
  std::vector<double> params = std::vector<double>(kNumParams, 0.0);
  std::unordered_map<std::string, double> globals;
  std::vector<Frame> frames;
  std::vector<Ctrl> ctrls;
  std::unordered_map<std::string, Pos> subs;  // the main program's subroutines
  // Subroutine files (o<name> call of a name.ngc, LinuxCNC's SUBROUTINE_PATH), innermost last.
  struct SubFile {
    std::string path;
    std::ifstream in;
    std::unique_ptr<LineReader> reader;
    std::unordered_map<std::string, Pos> subs;
  };
  std::vector<std::unique_ptr<SubFile>> subFiles;
  std::string mainFile;
  LineReader* mainReader = nullptr;
  std::unordered_map<std::string, Pos>& currentSubs() {
    return subFiles.empty() ? subs : subFiles.back()->subs;
  }
  // Leaves the subroutine files opened deeper than `depth` (a return, or an error unwinding).
  void closeSubFiles(size_t depth) {
    while (subFiles.size() > depth) subFiles.pop_back();
    reader = subFiles.empty() ? mainReader : subFiles.back()->reader.get();
    file = subFiles.empty() ? mainFile : subFiles.back()->path;
  }
  std::unordered_set<int> warnedM;
  bool warnedK0 = false, warnedONumber = false;
  std::string nameKey;  // reused for named-parameter lookups

  explicit Impl(InterpreterOptions o) : opts(std::move(o)) {}

  // ---- errors and warnings ----
  [[noreturn]] void fail(const std::string& msg, int line, int col = 0) const {
    throw InputError(msg, SourceLocation{file, line, col});
  }
  void warn(const std::string& msg, int line, int col = 0) {
    Diagnostic d{file, line, col, msg};
    if (warnings.size() < 1000) warnings.push_back(d);
    if (opts.onWarning) {
      opts.onWarning(d);
    } else {
      std::fprintf(stderr, "voxcam: warning: %s (%s:%d)\n", msg.c_str(), file.c_str(), line);
    }
  }

  // ---- parameters ----
  double numbered(int index, int col) override {
    if (index < 1 || index >= kNumParams)
      fail("parameter number out of range: #" + std::to_string(index), block.line, col);
    if (index >= 5420 && index <= 5428) {
      Vec4d p = programPos();
      if (index <= 5422) return p[index - 5420];
      if (index == 5423) return p[3];
      return 0.0;
    }
    if (index == 5424 || index == 5425) return programBC()[index - 5424];
    if (index == 5400) return tool;
    return params[size_t(index)];
  }
  std::unordered_map<std::string, double>& scopeFor(std::string_view name) {
    if (!name.empty() && name[0] == '_') return globals;
    if (frames.empty()) return globals;  // top level: LinuxCNC treats these as level-0 locals
    return frames.back().locals;
  }
  // LinuxCNC's predefined read-only named parameters (the ones that make sense here).
  bool predefined(std::string_view n, double& v) const {
    if (n.size() < 2 || n[0] != '_') return false;
    const Vec4d p = programPos();
    if (n == "_X") v = p[0];
    else if (n == "_Y") v = p[1];
    else if (n == "_Z") v = p[2];
    else if (n == "_A") v = p[3];
    else if (n == "_B") v = programBC()[0];
    else if (n == "_C") v = programBC()[1];
    else if (n == "_U" || n == "_V" || n == "_W") v = 0;
    else if (n == "_METRIC") v = inch ? 0 : 1;
    else if (n == "_IMPERIAL") v = inch ? 1 : 0;
    else if (n == "_ABSOLUTE") v = absolute ? 1 : 0;
    else if (n == "_INCREMENTAL") v = absolute ? 0 : 1;
    else if (n == "_CURRENT_TOOL") v = tool;
    else if (n == "_SELECTED_TOOL") v = selectedTool;
    else if (n == "_FEED") v = feed / toMm;
    else if (n == "_RPM") v = spindleRpm;
    else if (n == "_MOTION_MODE") v = motion;
    else if (n == "_PLANE") v = plane == Plane::XY ? 170 : plane == Plane::ZX ? 180 : 190;
    else if (n == "_COORD_SYSTEM") v = 540 + 10 * (coordSys <= 6 ? coordSys - 1 : 5) +
                                       (coordSys > 6 ? coordSys - 6 : 0);
    else if (n == "_CALL_LEVEL") v = double(frames.size());
    else return false;
    return true;
  }
  double named(std::string_view name, int col) override {
    nameKey.assign(name);
    auto& scope = scopeFor(name);
    auto it = scope.find(nameKey);
    double pv = 0;
    if (it == scope.end() && predefined(name, pv)) return pv;
    if (it == scope.end() && (nameKey == "_VALUE" || nameKey == "_VALUE_RETURNED")) return 0.0;
    if (it == scope.end())
      fail("named parameter #<" + nameKey + "> not defined", block.line, col);
    return it->second;
  }
  bool exists(std::string_view name) override {
    nameKey.assign(name);
    auto& scope = scopeFor(name);
    double pv = 0;
    return scope.count(nameKey) > 0 || predefined(name, pv);
  }
  void assign(const ParamAssign& a) {
    if (!a.name.empty()) {
      scopeFor(a.name)[a.name] = a.value;
    } else {
      if (a.index < 1 || a.index >= kNumParams)
        fail("parameter number out of range: #" + std::to_string(a.index), block.line, a.col);
      params[size_t(a.index)] = a.value;
    }
  }

  // ---- frames ----
  Vec4d offsets() const {
    Vec4d o;
    const size_t base = size_t(5221 + 20 * (coordSys - 1));
    const bool g92 = params[5210] != 0.0;
    for (int k = 0; k < 4; ++k)
      o[k] = params[base + size_t(k)] + (g92 ? params[size_t(5211 + k)] : 0.0);
    return o;
  }
  Vec4d programPos() const {
    Vec4d p = pos - offsets();
    for (int k = 0; k < 3; ++k) p[k] /= toMm;
    return p;
  }
  double scale(int axis) const { return axis < 3 ? toMm : 1.0; }
  // B and C: work offsets at parameters base + 4, + 5 of each system, G92 at 5215, 5216.
  Vec2d offsetsBC() const {
    const size_t base = size_t(5221 + 20 * (coordSys - 1));
    const bool g92 = params[5210] != 0.0;
    Vec2d o;
    for (int k = 0; k < 2; ++k)
      o[k] = params[base + 4 + size_t(k)] + (g92 ? params[size_t(5215 + k)] : 0.0);
    return o;
  }
  Vec2d programBC() const { return bc - offsetsBC(); }
  // End B/C of a motion block (G53: machine values).
  Vec2d targetBC(const Block& b, bool g53) const {
    Vec2d t = bc;
    const Vec2d off = offsetsBC();
    const char letters[2] = {'B', 'C'};
    for (int k = 0; k < 2; ++k) {
      if (!b.hasWord(letters[k])) continue;
      const double v = b.word(letters[k]);
      t[k] = g53 ? v : absolute ? v + off[k] : bc[k] + v;
    }
    return t;
  }

  // ---- header tools ----
  void resolveHeaderTools() {
    if (unitsResolved) return;
    unitsResolved = true;
    const double k = inch ? kMmPerInch : 1.0;
    for (ToolDef t : pendingHeader) {
      scaleTool(t, k);
      headerTools.emplace(t.number, t);
    }
    pendingHeader.clear();
  }
  void readComments(const LexedLine& l) {
    for (std::string_view c : l.comments) {
      try {
        parseStockComment(c, stockComment);
      } catch (const InputError&) {
        // "(stock box:…)" with bad numbers: not a stock description; a comment never stops a run.
      }
      size_t i = 0;
      while (i < c.size() && c[i] == ' ') ++i;
      if (i >= c.size() || (c[i] != 'T' && c[i] != 't')) continue;
      ToolDef t;
      if (!parseToolComment(c, t)) continue;
      if (headerTools.count(t.number)) continue;
      if (unitsResolved) {
        scaleTool(t, toMm);
        headerTools.emplace(t.number, t);
      } else {
        bool dup = false;
        for (const auto& p : pendingHeader) dup |= p.number == t.number;
        if (!dup) pendingHeader.push_back(t);
      }
    }
  }

  // A comment-only line (an operation heading in posted programs), trimmed; MSG/DEBUG/PRINT
  // controller comments are not headings.
  void headingComment(int line, std::string_view c) {
    while (!c.empty() && (c.front() == ' ' || c.front() == '\t')) c.remove_prefix(1);
    while (!c.empty() && (c.back() == ' ' || c.back() == '\t' || c.back() == '\r')) c.remove_suffix(1);
    if (c.empty()) return;
    const auto starts = [&](const char* p) {
      const size_t n = std::strlen(p);
      if (c.size() < n) return false;
      for (size_t i = 0; i < n; ++i)
        if (std::toupper(static_cast<unsigned char>(c[i])) != p[i]) return false;
      return true;
    };
    if (starts("MSG,") || starts("DEBUG,") || starts("PRINT,") || starts("LOG")) return;
    if (comp.queued()) return;  // (a heading between queued compensated moves would reorder)
    sink->onComment(line, std::string(c));
  }

  // ---- motion output ----
  // A move as the program states it (kind, line, feed, tool, spindle); `from`/`to` are set by
  // whoever sends it.
  Move moveTemplate(MoveKind kind, int line, double feedMmMin) const {
    Move m;
    m.kind = kind;
    m.line = line;
    m.feed = kind == MoveKind::Rapid ? 0.0 : feedMmMin;
    m.inverseTime = inverseTime && kind != MoveKind::Rapid;
    m.tool = tool;
    m.spindle = spindleRpm * spindleDir;
    m.toolLengthOffset = tlo;
    m.toBC = bcTarget;
    return m;
  }
  // Every move reaches the sink here: it starts where the tool is.
  void send(Move& m) {
    m.from = machine;
    m.fromBC = machineBC;
    machineBC = m.toBC;
    if (m.kind == MoveKind::Arc) m.center[planeAxes(m.plane).n] = m.from[planeAxes(m.plane).n];
    m.fromUnknown = firstSent;
    firstSent = false;
    machine = m.to;
    sink->onMove(m);
  }
  // What cutter compensation released (moves and the dwells queued behind them).
  void drainComp() {
    for (CutterComp::Out& o : compOut) {
      if (o.dwellSeconds >= 0) sink->onDwell(o.move.line, o.dwellSeconds);
      else send(o.move);
    }
    compOut.clear();
  }
  void emit(MoveKind kind, const Vec4d& to, int line, double feedMmMin) {
    Move m = moveTemplate(kind, line, feedMmMin);
    bc = bcTarget;
    firstMotion = false;
    if (comp.moving()) {
      comp.straight(m, to, pos, compOut);
      drainComp();
      return;
    }
    m.to = to;
    pos = to;
    send(m);
  }
  double feedFor(double lengthMm, double angleDeg, int line, int col) {
    // LinuxCNC: a move that turns only rotary axes reads F in deg/min, unconverted by G20.
    angleDeg = std::sqrt(angleDeg * angleDeg + (bcTarget - bc).squaredNorm());
    if (!inverseTime) return lengthMm > 1e-12 || angleDeg == 0.0 ? feed : feedProgrammed;
    double len = lengthMm > 1e-12 ? lengthMm : std::fabs(angleDeg);
    (void)line;
    (void)col;
    return inverseF * len;
  }
  void rapid(const Vec4d& to, int line) {
    if (firstMotion) resolveHeaderTools();
    emit(MoveKind::Rapid, to, line, 0.0);
  }
  void linear(const Vec4d& to, int line, int col) {
    if (firstMotion) resolveHeaderTools();
    if (!inverseTime && feed <= 0.0) fail("cannot do G1 with zero feed rate", line, col);
    double len = (to.head<3>() - pos.head<3>()).norm();
    emit(MoveKind::Feed, to, line, feedFor(len, to[3] - pos[3], line, col));
  }
  void cycleFeed(const Vec4d& to, int line) {
    emit(MoveKind::Feed, to, line, feed);
  }

  // ---- block execution ----
  bool hasAxis(const Block& b) const {
    constexpr uint32_t axes = (1u << ('X' - 'A')) | (1u << ('Y' - 'A')) | (1u << ('Z' - 'A')) |
                              (1u << ('A' - 'A')) | (1u << ('B' - 'A')) | (1u << ('C' - 'A')) |
                              (1u << (kPolarDistanceLetter - 'A')) |
                              (1u << (kPolarAngleLetter - 'A'));
    return (b.has & axes) != 0;
  }
  static int axisIndex(char c) {
    switch (c) {
      case 'X': return 0;
      case 'Y': return 1;
      case 'Z': return 2;
      case 'A': return 3;
    }
    return -1;
  }
  static constexpr char kAxes[4] = {'X', 'Y', 'Z', 'A'};
  static constexpr char kAxes6[6] = {'X', 'Y', 'Z', 'A', 'B', 'C'};
  double axisPos(int k) const { return k < 4 ? pos[k] : bc[k - 4]; }
  static constexpr char kPolarR = kPolarDistanceLetter, kPolarA = kPolarAngleLetter;

  // End point of a motion from the axis words (find_ends), machine frame.
  Vec4d target(const Block& b, bool g53) const {
    // After the entry move the in-plane axes a block leaves out (or moves incrementally) are
    // the programmed point's, not the compensated tool's (LinuxCNC find_ends).
    Vec4d t = pos;
    if (comp.middle() && !g53) {
      const PlaneAxes ax = planeAxes(comp.plane());
      t[ax.a] = comp.programmed()[ax.a];
      t[ax.b] = comp.programmed()[ax.b];
    }
    const Vec4d base = t;
    const Vec4d off = offsets();
    if (b.hasWord(kPolarR) || b.hasWord(kPolarA)) {
      // LinuxCNC polar coordinates: @ distance and ^ angle (deg) from the XY origin (G90).
      const int col = b.hasWord(kPolarR) ? b.wordCol(kPolarR) : b.wordCol(kPolarA);
      if (b.hasWord('X') || b.hasWord('Y'))
        fail("cannot use polar coordinates (@ ^) with X or Y words", b.line, col);
      if (g53) fail("polar coordinates (@ ^) cannot be used with G53", b.line, col);
      // G91: the words add to the current point's polar distance and angle.
      Vec4d p = base - off;
      for (int k = 0; k < 3; ++k) p[k] /= toMm;
      const double r0 = std::hypot(p[0], p[1]), th0 = radToDeg(std::atan2(p[1], p[0]));
      const double dr = b.hasWord(kPolarR) ? b.word(kPolarR) : (absolute ? r0 : 0.0);
      const double dth = b.hasWord(kPolarA) ? b.word(kPolarA) : (absolute ? th0 : 0.0);
      const double radius = absolute ? dr : r0 + dr;
      const double theta = degToRad(absolute ? dth : th0 + dth);
      t[0] = radius * std::cos(theta) * toMm + off[0];
      t[1] = radius * std::sin(theta) * toMm + off[1];
    }
    for (int k = 0; k < 4; ++k) {
      if (!b.hasWord(kAxes[k])) continue;
      const double v = b.word(kAxes[k]) * scale(k);
      // G53 is the machine position of the spindle: the tip is one tool length below it.
      if (g53) t[k] = k == 2 ? v - tlo : v;
      else if (absolute) t[k] = v + off[k];
      else t[k] = base[k] + v;
    }
    return t;
  }

  void execute(Block& b) {
    const int L = b.line;
    checkWordRanges(b);
    // Unsupported axes and words.
    for (char c : {'U', 'V', 'W'})
      if (b.hasWord(c)) fail(std::string(1, c) + " axis words are not supported", L, b.wordCol(c));
    for (auto [code, col] : b.unknownM) {
      if (code == 98 || code == 99) fail("M98/M99 Fanuc subprograms are not supported", L, col);
      if (warnedM.insert(code).second)
        warn("unknown M code M" + std::to_string(code) + " ignored", L, col);
    }
    // 3. feed mode
    if (int g = b.g[kGFeedMode]; g != kNoCode) {
      if (g == 950) fail("G95 (feed per revolution) is not supported", L, b.gCol[kGFeedMode]);
      inverseTime = g == 930;
    }
    // 4. feed
    if (b.hasWord('F')) {
      const double f = b.word('F');
      if (inverseTime) {
        inverseF = f;
      } else {
        feed = f * toMm;
        feedProgrammed = f;
      }
    } else if (inverseTime) {
      inverseF = 0;
    }
    // 5. spindle speed
    if (b.hasWord('S')) spindleRpm = b.word('S');
    // 6. select tool
    if (b.hasWord('T')) selectedTool = int(std::llround(b.word('T')));
    // 8. tool change
    if (int m = b.m[kMToolChange]; m != kNoCode) {
      if (m == 6) {
        tool = selectedTool;
      } else {
        if (!b.hasWord('Q')) fail("Q word missing with M61", L, b.mCol[kMToolChange]);
        tool = int(std::llround(b.word('Q')));
      }
      // LinuxCNC re-reads the position after a tool change: the tool is where it is (after G40
      // the interpreter's point was the programmed one).
      pos = machine;
      sink->onToolChange(L, tool);
    }
    // 9. spindle
    if (int m = b.m[kMSpindle]; m != kNoCode) {
      if (m == 3) spindleDir = 1;
      else if (m == 4) spindleDir = -1;
      else if (m == 5) spindleDir = 0;
    }
    // 14. dwell
    const int g0 = b.g[kGNonModal];
    if (g0 == 40) {
      if (!b.hasWord('P')) fail("dwell time P word missing with G4", L, b.gCol[kGNonModal]);
      comp.dwell(L, b.word('P'), compOut);  // waits behind a compensated move, as LinuxCNC's
      drainComp();
    }
    // 15. plane
    if (int g = b.g[kGPlane]; g != kNoCode) {
      const Plane want = g == 170 ? Plane::XY : g == 180 ? Plane::ZX : Plane::YZ;
      if (comp.on() && want != plane)
        fail("cannot change planes with cutter radius compensation on", L, b.gCol[kGPlane]);
      if (comp.on() && want == Plane::YZ)
        fail("cutter radius compensation is allowed only in the XY and XZ planes", L,
             b.gCol[kGPlane]);
      if (g == 170) plane = Plane::XY;
      else if (g == 180) plane = Plane::ZX;
      else if (g == 190) plane = Plane::YZ;
      else fail(gCodeName(g) + " is not supported", L, b.gCol[kGPlane]);
    }
    // 16. units
    if (int g = b.g[kGUnits]; g != kNoCode) {
      inch = g == 200;
      toMm = inch ? kMmPerInch : 1.0;
      resolveHeaderTools();
    }
    // 17. cutter radius compensation
    if (int g = b.g[kGCutterComp]; g != kNoCode) {
      cutterComp(b, g);
    } else if (b.hasWord('D') && opts.dialect == Dialect::LinuxCNC) {
      fail("D word with no G41 or G42 to use it", L, b.wordCol('D'));
    }
    // 18. tool length offset
    if (int g = b.g[kGToolLength]; g != kNoCode) {
      if (g == 490) {
        tlo = 0;
      } else if (g == 430) {
        int h = b.hasWord('H') ? int(std::llround(b.word('H'))) : tool;
        auto it = opts.toolTable.find(h);
        tlo = it != opts.toolTable.end() ? it->second.lengthOffset : 0.0;
      } else if (g == 431) {
        tlo = b.hasWord('Z') ? b.word('Z') * toMm : (b.hasWord('K') ? b.word('K') * toMm : 0.0);
        b.has &= ~(1u << ('Z' - 'A'));
      } else {  // G43.2: add
        int h = b.hasWord('H') ? int(std::llround(b.word('H'))) : tool;
        auto it = opts.toolTable.find(h);
        tlo += it != opts.toolTable.end() ? it->second.lengthOffset : 0.0;
      }
    }
    // 19. coordinate system
    if (int g = b.g[kGCoordSys]; g != kNoCode) {
      if (comp.on())
        fail("cannot change coordinate systems with cutter radius compensation on", L,
             b.gCol[kGCoordSys]);
      static constexpr int kCodes[9] = {540, 550, 560, 570, 580, 590, 591, 592, 593};
      for (int i = 0; i < 9; ++i)
        if (kCodes[i] == g) coordSys = i + 1;
      params[5220] = coordSys;
    }
    // 20. path control: accepted, no effect on the path. 21. distance modes
    if (b.g[kGPathControl] != kNoCode && comp.on())
      fail("cannot change control mode with cutter radius compensation on", L,
           b.gCol[kGPathControl]);
    if (int g = b.g[kGDistance]; g != kNoCode) absolute = g == 900;
    if (int g = b.g[kGArcDistance]; g != kNoCode) arcAbsolute = g == 901;
    // 22. retract mode
    if (int g = b.g[kGRetract]; g != kNoCode) {
      if (comp.on())
        fail("cannot change retract mode with cutter radius compensation on", L, b.gCol[kGRetract]);
      retractOldZ = g == 980;
    }
    if (b.g[kGLatheDiameter] == 70)
      fail("G7 (lathe diameter mode) is not supported", L, b.gCol[kGLatheDiameter]);
    if (b.g[kGSpindleMode] == 960)
      fail("G96 (constant surface speed) is not supported", L, b.gCol[kGSpindleMode]);
    // 23. G28/G30, G10, G92
    bool axesUsed = false;
    bool g53 = false;
    if (comp.on()) {
      const int col = b.gCol[kGNonModal];
      if (g0 == 280 || g0 == 300) fail("cannot use G28 or G30 with cutter radius compensation", L, col);
      if (g0 == 281 || g0 == 301)
        fail("cannot set a reference point with cutter radius compensation on", L, col);
      if (g0 == 920 || g0 == 921 || g0 == 922 || g0 == 923 || g0 == 520)
        fail("cannot change axis offsets with cutter radius compensation on", L, col);
    }
    switch (g0) {
      case kNoCode: case 40: break;
      case 530: g53 = true; break;
      case 100: g10(b); axesUsed = true; break;
      case 280: case 300: home(b, g0 == 280); axesUsed = true; break;
      case 281: case 301: {
        const int base = g0 == 281 ? 5161 : 5181;
        for (int k = 0; k < 4; ++k) params[size_t(base + k)] = pos[k] + (k == 2 ? tlo : 0.0);
        break;
      }
      case 920: case 520: g92(b, g0 == 520); axesUsed = true; break;
      case 921:
        for (int k = 0; k < 9; ++k) params[size_t(5211 + k)] = 0;
        params[5210] = 0;
        break;
      case 922: params[5210] = 0; break;
      case 923: params[5210] = 1; break;
      default: fail(gCodeName(g0) + " is not supported", L, b.gCol[kGNonModal]);
    }
    // 24. motion
    int mv = b.g[kGMotion];
    const int mvCol = mv != kNoCode ? b.gCol[kGMotion] : 0;
    const bool axes = hasAxis(b) && !axesUsed;
    if (mv == kNoCode && axes) {
      mv = motion;
      if (mv == 800) {
        if (opts.dialect == Dialect::Fanuc) {
          mv = motionBeforeCycle;
        } else {
          int col = 0;
          for (char c : {'X', 'Y', 'Z', 'A', 'B', 'C'})
            if (b.hasWord(c)) { col = b.wordCol(c); break; }
          fail("cannot use axis values without a G code that uses them (G80 is active)", L, col);
        }
      }
    }
    if (g53 && mv != 0 && mv != 10)
      fail("must use G0 or G1 with G53", L, b.gCol[kGNonModal]);
    if (g53 && comp.moving()) fail("cannot use G53 with cutter radius compensation", L, b.gCol[kGNonModal]);
    if (g53 && !absolute) fail("cannot use G53 incremental", L, b.gCol[kGNonModal]);
    if (mv != kNoCode) doMotion(b, mv, mvCol, axes, g53);
    // 25. stop: a stop ends a compensated move where the tool is (LinuxCNC convert_stop)
    if (int m = b.m[kMStop]; m != kNoCode) {
      comp.flush(pos, L, compOut);
      drainComp();
      if (m == 2 || m == 30) {
        ended = true;
        comp.reset();
      }
    }
  }

  void g10(Block& b) {
    const int L = b.line;
    const int col = b.gCol[kGNonModal];
    if (!b.hasWord('L')) fail("L word missing with G10", L, col);
    const int l = int(std::llround(b.word('L')));
    if (l == 1 || l == 10 || l == 11) {
      warn("G10 L" + std::to_string(l) + " (tool table) ignored", L, col);
      return;
    }
    if (l != 2 && l != 20) fail("G10 L" + std::to_string(l) + " is not supported", L, col);
    if (!b.hasWord('P')) fail("P word missing with G10 L" + std::to_string(l), L, col);
    int p = int(std::llround(b.word('P')));
    if (p == 0) p = coordSys;
    if (p < 1 || p > 9) fail("G10 P number out of range (1-9)", L, b.wordCol('P'));
    if (comp.on() && p == coordSys)
      fail("cannot change the active coordinate system with cutter radius compensation on", L, col);
    if (b.hasWord('R') && b.word('R') != 0.0)
      fail("G10 L2 R (XY rotation) is not supported", L, b.wordCol('R'));
    const size_t base = size_t(5221 + 20 * (p - 1));
    const bool g92on = params[5210] != 0.0;
    for (int k = 0; k < 6; ++k) {
      if (!b.hasWord(kAxes6[k])) continue;
      const double v = b.word(kAxes6[k]) * scale(k);
      if (l == 2) {
        params[base + size_t(k)] = v;
      } else {
        params[base + size_t(k)] = axisPos(k) - v - (g92on ? params[size_t(5211 + k)] : 0.0);
      }
    }
  }

  void g92(Block& b, bool g52) {
    const size_t base = size_t(5221 + 20 * (coordSys - 1));
    const bool g92on = params[5210] != 0.0;
    for (int k = 0; k < 6; ++k) {
      if (!b.hasWord(kAxes6[k])) {
        if (!g92on) params[size_t(5211 + k)] = 0.0;
        continue;
      }
      const double v = b.word(kAxes6[k]) * scale(k);
      params[size_t(5211 + k)] = g52 ? v : axisPos(k) - params[base + size_t(k)] - v;
    }
    params[5210] = 1;
  }

  void home(Block& b, bool g28) {
    const int L = b.line;
    const Vec4d mid = target(b, false);
    rapid(mid, L);
    const int base = g28 ? 5161 : 5181;
    Vec4d end = mid;
    const bool none = !hasAxis(b);
    for (int k = 0; k < 4; ++k)
      // The stored positions are the spindle's; the tip is a tool length below.
      if (none || b.hasWord(kAxes[k])) end[k] = params[size_t(base + k)] - (k == 2 ? tlo : 0.0);
    rapid(end, L);
  }

  void doMotion(Block& b, int mv, int mvCol, bool axes, bool g53) {
    const int L = b.line;
    // A motion G code on the line moves even without axis words (LinuxCNC emits the zero-length
    // move; G2/G3 with only I/J make a full circle).
    const bool explicitMotion = b.g[kGMotion] != kNoCode;
    bcTarget = mv == 0 || mv == 10 || mv == 20 || mv == 30 ? targetBC(b, g53) : bc;
    const bool isCycle = mv == 730 || mv == 810 || mv == 820 || mv == 830 || mv == 850 || mv == 890;
    if (!isCycle) cycleIlValid = false;
    switch (mv) {
      case 800:
        if (axes) fail("cannot use axis values with G80", L, mvCol);
        motion = 800;
        if (opts.dialect != Dialect::LinuxCNC) motion = motionBeforeCycle;
        return;
      case 0:
        arcNotAllowed = false;
        motion = 0;
        motionBeforeCycle = 0;
        if (axes || explicitMotion) rapid(target(b, g53), L);
        return;
      case 10:
        arcNotAllowed = false;
        motion = 10;
        motionBeforeCycle = 10;
        if (axes || explicitMotion) {
          if (inverseTime && !b.hasWord('F'))
            fail("F word missing with inverse time G1 move", L, mvCol);
          linear(target(b, g53), L, mvCol);
        }
        return;
      case 20: case 30:
        motion = mv;
        if (!axes && !explicitMotion) return;
        arc(b, mv == 20, mvCol);
        return;
      case 730: case 810: case 820: case 830: case 850: case 890:
        cycle(b, mv, mvCol);
        return;
      default:
        fail(gCodeName(mv) + " is not supported", L, mvCol);
    }
  }

  void arc(Block& b, bool cw, int mvCol) {
    const int L = b.line;
    if (firstMotion) resolveHeaderTools();
    if (inverseTime && !b.hasWord('F')) fail("F word missing with inverse time arc move", L, mvCol);
    if (!inverseTime && feed <= 0.0) fail("cannot make arc with zero feed rate", L, mvCol);
    if (arcNotAllowed)
      fail("the move just after exiting cutter compensation mode (G40) must be straight, not an "
           "arc",
           L, mvCol);
    const PlaneAxes ax = planeAxes(plane);
    const Vec4d end = target(b, false);
    const char offLetter[3] = {'I', 'J', 'K'};
    const char offA = offLetter[ax.a], offB = offLetter[ax.b], offN = offLetter[ax.n];
    const char* planeName = plane == Plane::XY ? "XY" : plane == Plane::ZX ? "XZ" : "YZ";
    if (b.hasWord(offN)) {
      if (b.word(offN) == 0.0) {
        if (!warnedK0) {
          warnedK0 = true;
          warn(std::string(1, offN) + "0 given for an arc in the " + planeName +
                   " plane (accepted; LinuxCNC refuses it)",
               L, b.wordCol(offN));
        }
      } else {
        fail(std::string(1, offN) + " word given for arc in " + planeName + " plane", L,
             b.wordCol(offN));
      }
    }
    int p = 1;
    if (b.hasWord('P')) {
      double pv = b.word('P');
      p = int(std::llround(pv));
      if (p < 1 || std::fabs(pv - p) > 1e-9) fail("P word of an arc must be a positive integer", L, b.wordCol('P'));
    }
    // The arc starts at the programmed point under compensation (the entry arc: at the tool).
    const Vec4d& start = comp.middle() ? comp.programmed() : pos;
    const double sa = start[ax.a], sb = start[ax.b];
    const double ea = end[ax.a], eb = end[ax.b];
    double ca = 0, cb = 0;
    const double k = toMm;
    if (b.hasWord('R')) {
      if (b.hasWord(offA) || b.hasWord(offB))
        fail("mixed radius-ijk format for arc", L, b.wordCol('R'));
      const double radius = b.word('R') * k;
      const double tol = kRadiusTolInch * kMmPerInch;
      if (ea == sa && eb == sb)
        fail("R-format arc ends at its start point (a full circle needs I/J/K)", L, b.wordCol('R'));
      const double absR = std::fabs(radius);
      const double ma = 0.5 * (ea + sa), mb = 0.5 * (eb + sb);
      double half = std::hypot(ma - ea, mb - eb);
      if (half - absR > tol) fail("arc radius too small to reach end point", L, b.wordCol('R'));
      if (half / absR > 1 - 1e-12) half = absR;
      double theta = std::atan2(eb - sb, ea - sa);
      theta += ((cw && radius > 0) || (!cw && radius < 0)) ? -kPi / 2 : kPi / 2;
      const double turn2 = std::asin(half / absR);
      const double off = absR * std::cos(turn2);
      ca = ma + off * std::cos(theta);
      cb = mb + off * std::sin(theta);
    } else {
      if (!b.hasWord(offA) && !b.hasWord(offB))
        fail(std::string(1, offA) + " and " + offB + " words missing for arc in " + planeName +
                 " plane",
             L, mvCol);
      const double ia = b.hasWord(offA) ? b.word(offA) * k : 0.0;
      const double ib = b.hasWord(offB) ? b.word(offB) * k : 0.0;
      if (arcAbsolute) {
        const Vec4d o = offsets();
        ca = ia + o[ax.a];
        cb = ib + o[ax.b];
      } else {
        ca = sa + ia;
        cb = sb + ib;
      }
      const double r1 = std::hypot(ca - sa, cb - sb);
      const double r2 = std::hypot(ca - ea, cb - eb);
      const double radiusTol = kRadiusTolInch * kMmPerInch;
      const int col = b.hasWord(offA) ? b.wordCol(offA) : b.wordCol(offB);
      if (r1 < radiusTol || r2 < radiusTol) fail("zero-radius arc", L, col);
      const double absErr = std::fabs(r1 - r2);
      const double relErr = absErr / std::max(r1, r2);
      const double absTol = std::max(inch ? kCenterArcTolInch * kMmPerInch : kCenterArcTolMm,
                                     opts.arcTolerance);
      // LinuxCNC 2.9.0 (the oracle) accepts these files' arcs: only the absolute check applies
      // unless the relative error is also large.
      if (absErr > absTol && relErr > kSpiralRelTol) {
        char msg[200];
        std::snprintf(msg, sizeof msg,
                      "radius to end of arc differs from radius to start: r1=%.4f r2=%.4f mm",
                      r1, r2);
        fail(msg, L, col);
      }
    }
    Move m = moveTemplate(MoveKind::Arc, L, feed);
    m.to = end;
    m.center = pos.head<3>();
    m.center[ax.a] = ca;
    m.center[ax.b] = cb;
    m.plane = plane;
    m.cw = cw;
    m.turns = p - 1;
    if (inverseTime) {
      // Helix length: swept angle times radius, combined with the normal travel.
      double a0 = std::atan2(sb - cb, sa - ca), a1 = std::atan2(eb - cb, ea - ca);
      double sweep = cw ? a0 - a1 : a1 - a0;
      while (sweep <= 1e-12) sweep += 2 * kPi;
      sweep += 2 * kPi * (p - 1);
      const double r = std::hypot(sa - ca, sb - cb);
      const double len = std::hypot(sweep * r, end[ax.n] - pos[ax.n]);
      m.feed = inverseF * (len > 1e-12 ? len : std::fabs(end[3] - pos[3]));
    }
    bc = bcTarget;
    firstMotion = false;
    if (comp.moving()) {
      comp.arc(m, end, ca, cb, cw ? -p : p, pos, compOut);
      drainComp();
      return;
    }
    pos = end;
    send(m);
  }

  // G40, G41/G42 (D: a tool's diameter from the tool table, the program's header comments or
  // the fallback), G41.1/G42.1 (D: the diameter itself).
  void cutterComp(const Block& b, int g) {
    const int L = b.line, col = b.gCol[kGCutterComp];
    if (g == 400) {
      const bool was = comp.moving() && !comp.firstMove();
      pos = comp.stop(pos, L, compOut);
      drainComp();
      if (was) arcNotAllowed = true;
      return;
    }
    const std::string name = gCodeName(g);
    if (plane == Plane::YZ)
      fail("cutter radius compensation is allowed only in the XY and XZ planes", L, col);
    if (comp.on()) fail("cannot turn cutter radius compensation on when it is on", L, col);
    double diameter = 0;
    if (g == 411 || g == 421) {
      if (!b.hasWord('D')) fail(name + " with no D word", L, col);
      if (b.hasWord('L')) fail(name + " with an L word (lathe tool orientation) is not supported", L, b.wordCol('L'));
      diameter = b.word('D') * toMm;
    } else {
      int number = tool;
      if (b.hasWord('D')) {
        const double d = b.word('D');
        if (std::fabs(d - std::round(d)) > 1e-4)
          fail(name + " requires the D word to be a whole number", L, b.wordCol('D'));
        if (d < 0) fail("negative D word (tool radius index) used", L, b.wordCol('D'));
        number = int(std::llround(d));
      }
      resolveHeaderTools();
      if (auto it = opts.toolTable.find(number); it != opts.toolTable.end()) {
        diameter = it->second.diameter;
      } else if (auto c = opts.cutterDiameters.find(number); c != opts.cutterDiameters.end()) {
        diameter = c->second;
      } else if (opts.compDiameter > 0) {
        diameter = opts.compDiameter;
      } else if (auto h = headerTools.find(number); h != headerTools.end()) {
        diameter = h->second.diameter;
      } else if (number != 0) {
        fail(name + ": no diameter known for tool " + std::to_string(number) +
                 " (give a tool table, a header comment or --tool)",
             L, b.hasWord('D') ? b.wordCol('D') : col);
      }
    }
    comp.start(g == 410 || g == 411 ? CompSide::Left : CompSide::Right, diameter / 2, plane,
               toMm);
  }

  void cycle(Block& b, int mv, int mvCol) {
    const int L = b.line;
    if (firstMotion) resolveHeaderTools();
    if (feed <= 0.0) fail("cannot feed with zero feed rate", L, mvCol);
    if (inverseTime) fail("cannot use inverse time feed with canned cycles", L, mvCol);
    if (comp.on()) fail("cannot use canned cycles with cutter radius compensation on", L, mvCol);
    const bool fresh = motion != mv;
    if (fresh && (motion == 0 || motion == 10)) motionBeforeCycle = motion;
    const PlaneAxes ax = planeAxes(plane);
    const char letters[3] = {'X', 'Y', 'Z'};
    const char la = letters[ax.a], lb = letters[ax.b], lc = letters[ax.n];
    double rRaw;
    if (b.hasWord('R')) rRaw = b.word('R');
    else if (!fresh) rRaw = cycleR;
    else fail("R clearance plane unspecified in canned cycle", L, mvCol);
    int repeat = 1;
    if (b.hasWord('L')) {
      repeat = int(std::llround(b.word('L')));
      if (repeat == 0) fail("cannot do zero repeats of canned cycle", L, b.wordCol('L'));
      if (repeat < 0) fail("negative L word used in canned cycle", L, b.wordCol('L'));
    }
    const bool polar = b.hasWord(kPolarR) || b.hasWord(kPolarA);
    if (polar && plane != Plane::XY)
      fail("polar coordinates (@ ^) in a canned cycle need the XY plane (G17)", L,
           b.hasWord(kPolarR) ? b.wordCol(kPolarR) : b.wordCol(kPolarA));
    if (polar && (b.hasWord('X') || b.hasWord('Y')))
      fail("cannot use polar coordinates (@ ^) with X or Y words", L,
           b.hasWord(kPolarR) ? b.wordCol(kPolarR) : b.wordCol(kPolarA));
    if (fresh && !b.hasWord(lc))
      fail(std::string(1, lc) + " value unspecified in canned cycle", L, mvCol);
    const double ccRaw = b.hasWord(lc) ? b.word(lc) : cycleCC;
    double q = 0, pDwell = 0;
    if (mv == 730 || mv == 830) {
      if (fresh && !b.hasWord('Q')) fail("Q word missing with " + gCodeName(mv), L, mvCol);
      q = b.hasWord('Q') ? b.word('Q') : cycleQ;
      if (q <= 0.0) fail("negative or zero Q value used", L, b.hasWord('Q') ? b.wordCol('Q') : mvCol);
      cycleQ = q;
    }
    if (mv == 820 || mv == 890) {
      if (fresh && !b.hasWord('P'))
        fail("dwell time P word missing with " + gCodeName(mv), L, mvCol);
      pDwell = b.hasWord('P') ? b.word('P') : cycleP;
      cycleP = pDwell;
    }
    // LinuxCNC convert_cycle_xy (and _yz, _zx), in the machine frame.
    const Vec4d off = offsets();
    const double k = toMm;
    double currentCC = pos[ax.n];
    double oldCC;
    if (cycleIlValid) {
      oldCC = cycleIl;
    } else {
      oldCC = cycleIl = currentCC;
      cycleIlValid = true;
    }
    double aa, bb, aaInc = 0, bbInc = 0, rInc = 0, thInc = 0, r, cc;
    if (absolute) {
      r = rRaw * k + off[ax.n];
      cc = ccRaw * k + off[ax.n];
      if (polar) {
        // @ and ^ about the program origin; a missing one is the current point's.
        const double px = (pos[0] - off[0]) / k, py = (pos[1] - off[1]) / k;
        const double radius = b.hasWord(kPolarR) ? b.word(kPolarR) : std::hypot(py, px);
        const double theta = b.hasWord(kPolarA) ? degToRad(b.word(kPolarA)) : std::atan2(py, px);
        aa = radius * std::cos(theta) * k + off[0];
        bb = radius * std::sin(theta) * k + off[1];
      } else {
        aa = b.hasWord(la) ? b.word(la) * k + off[ax.a] : pos[ax.a];
        bb = b.hasWord(lb) ? b.word(lb) * k + off[ax.b] : pos[ax.b];
      }
    } else {
      aaInc = b.hasWord(la) ? b.word(la) * k : 0.0;
      bbInc = b.hasWord(lb) ? b.word(lb) * k : 0.0;
      if (b.hasWord(kPolarR)) rInc = b.word(kPolarR);
      if (b.hasWord(kPolarA)) thInc = degToRad(b.word(kPolarA));
      r = rRaw * k + oldCC;
      cc = r + ccRaw * k;
      aa = pos[ax.a];
      bb = pos[ax.b];
    }
    if (r < cc) fail("R less than " + std::string(1, lc) + " in canned cycle", L, mvCol);
    auto at = [&](double a, double bv, double c) {
      Vec4d p = pos;
      p[ax.a] = a;
      p[ax.b] = bv;
      p[ax.n] = c;
      return p;
    };
    // Below the R plane: straight up to it first.
    if (oldCC < r) {
      rapid(at(pos[ax.a], pos[ax.b], r), L);
      oldCC = r;
      currentCC = oldCC;
    }
    const double clear = retractOldZ ? oldCC : r;
    const double delta = q * k;
    if ((mv == 730 || mv == 830) && !((r - cc) / delta <= kMaxPecks))
      fail("Q value gives more than 1000000 pecks per hole", L, b.hasWord('Q') ? b.wordCol('Q') : mvCol);
    for (int i = repeat; i > 0; --i) {
      aa += aaInc;
      bb += bbInc;
      if (rInc != 0.0 || thInc != 0.0) {
        // G91 polar: the radius, then the angle, of the point about the program origin grow.
        double px = (aa - off[0]) / k, py = (bb - off[1]) / k;
        if (px == 0 && py == 0)
          fail("incremental motion with polar coordinates is indeterminate when at the origin", L,
               mvCol);
        if (rInc != 0.0) {
          const double th = std::atan2(py, px), rad = std::hypot(py, px) + rInc;
          px = rad * std::cos(th), py = rad * std::sin(th);
        }
        if (thInc != 0.0) {
          const double th = std::atan2(py, px) + thInc, rad = std::hypot(py, px);
          px = rad * std::cos(th), py = rad * std::sin(th);
        }
        aa = px * k + off[0];
        bb = py * k + off[1];
      }
      if (i == repeat && currentCC > r) {
        rapid(at(aa, bb, currentCC), L);
        rapid(at(aa, bb, r), L);
      } else {
        rapid(at(aa, bb, clear), L);
        if (clear > r) rapid(at(aa, bb, r), L);
      }
      switch (mv) {
        case 810:
          cycleFeed(at(aa, bb, cc), L);
          rapid(at(aa, bb, clear), L);
          break;
        case 820:
          cycleFeed(at(aa, bb, cc), L);
          sink->onDwell(L, pDwell);
          rapid(at(aa, bb, clear), L);
          break;
        case 850:  // LinuxCNC: feed out to R, then rapid to the clearance (G98)
          cycleFeed(at(aa, bb, cc), L);
          cycleFeed(at(aa, bb, r), L);
          rapid(at(aa, bb, clear), L);
          break;
        case 890:
          cycleFeed(at(aa, bb, cc), L);
          sink->onDwell(L, pDwell);
          cycleFeed(at(aa, bb, clear), L);
          break;
        case 730:
        case 830: {
          for (double depth = r - delta; depth > cc; depth -= delta) {
            cycleFeed(at(aa, bb, depth), L);
            if (mv == 830) rapid(at(aa, bb, r), L);  // LinuxCNC 2.9: back to R between pecks
            rapid(at(aa, bb, depth + kG83RapidDeltaMm), L);
          }
          cycleFeed(at(aa, bb, cc), L);
          rapid(at(aa, bb, clear), L);
          break;
        }
      }
    }
    cycleR = rRaw;
    cycleCC = ccRaw;
    motion = mv;
  }

  // ---- O-words ----
  enum class SkipMode { None, If, ToEnd };
  SkipMode skip = SkipMode::None;
  std::string skipLabel;
  OKeyword skipUntil = OKeyword::EndIf;

  void startSkip(SkipMode mode, const std::string& label, OKeyword until) {
    skip = mode;
    skipLabel = label;
    skipUntil = until;
  }

  // Handles an O-word line while skipping; returns true when skipping ends.
  void skipLine(Block& b) {
    const OWord& o = b.oword;
    if (!o.present || o.label != skipLabel) return;
    if (skip == SkipMode::If) {
      Ctrl& c = ctrls.back();
      if (o.keyword == OKeyword::EndIf) {
        ctrls.pop_back();
        skip = SkipMode::None;
      } else if (!c.taken && o.keyword == OKeyword::ElseIf) {
        if (!o.hasValue) fail("elseif needs a [condition]", b.line, o.col);
        if (o.value != 0.0) {
          c.taken = true;
          skip = SkipMode::None;
        }
      } else if (!c.taken && o.keyword == OKeyword::Else) {
        c.taken = true;
        skip = SkipMode::None;
      }
      return;
    }
    if (o.keyword == skipUntil) skip = SkipMode::None;
  }

  // Whether a line is "O<skipLabel> <keyword>" (cheap token check while skipping).
  bool isSkipTarget(const LexedLine& l) const {
    const auto& t = l.tokens;
    size_t i = (t.size() >= 2 && t[0].kind == TokenKind::Word && t[0].code == 'N') ? 2 : 0;
    if (i + 2 >= t.size()) return false;
    if (t[i].kind != TokenKind::Word || t[i].code != 'O' || t[i + 2].kind != TokenKind::Keyword)
      return false;
    const OKeyword kw = OKeyword(t[i + 2].code);
    if (skip == SkipMode::If
            ? (kw != OKeyword::ElseIf && kw != OKeyword::Else && kw != OKeyword::EndIf)
            : kw != skipUntil)
      return false;
    if (t[i + 1].kind == TokenKind::Name) return t[i + 1].text == skipLabel;
    if (t[i + 1].kind == TokenKind::Number)
      return std::to_string((long long)std::llround(t[i + 1].value)) == skipLabel;
    return false;
  }

  Ctrl* findLoop(const std::string& label) {
    for (size_t i = ctrls.size(); i-- > 0;)
      if (ctrls[i].label == label && ctrls[i].kind != CtrlKind::If) return &ctrls[i];
    return nullptr;
  }

  // Looks ahead in the current file for "o<label> sub"; remembers every definition it passes.
  bool scanSub(const std::string& label) {
    const Pos back = reader->tell();
    std::string_view text;
    int no = 0;
    Pos start;
    LexedLine l;
    Lexer lx;
    while (reader->next(text, no, start)) {
      lx.lex(text, file, no, l);
      const auto& t = l.tokens;
      size_t i = (t.size() >= 2 && t[0].kind == TokenKind::Word && t[0].code == 'N') ? 2 : 0;
      if (i + 2 < t.size() && t[i].kind == TokenKind::Word && t[i].code == 'O' &&
          t[i + 2].kind == TokenKind::Keyword && OKeyword(t[i + 2].code) == OKeyword::Sub) {
        std::string lab = t[i + 1].kind == TokenKind::Name
                              ? std::string(t[i + 1].text)
                              : std::to_string((long long)std::llround(t[i + 1].value));
        currentSubs()[lab] = reader->tell();
        if (lab == label) {
          reader->seek(back);
          return true;
        }
      }
    }
    reader->seek(back);
    return false;
  }

  // "name.ngc" (LinuxCNC lower-cases o<Name>) in the program's folder, then in each
  // opts.subroutinePath folder.
  static std::string subFileName(const std::string& label) {
    std::string name = label;
    for (char& c : name) c = char(std::tolower(static_cast<unsigned char>(c)));
    return name + ".ngc";
  }
  std::string findSubFile(const std::string& label) const {
    if (label.empty() || std::isdigit(static_cast<unsigned char>(label[0]))) return {};
    const std::string name = subFileName(label);
    std::vector<std::filesystem::path> dirs;
    dirs.push_back(std::filesystem::path(mainFile).parent_path());
    for (const std::string& d : opts.subroutinePath) dirs.emplace_back(d);
    for (const auto& d : dirs) {
      std::error_code ec;
      const auto p = (d.empty() ? std::filesystem::path(".") : d) / name;
      if (std::filesystem::is_regular_file(p, ec)) return p.string();
    }
    return {};
  }

  // Where a call goes: a subroutine of the current file, or of its own file (opened here; the
  // reader and the file name of errors switch to it).
  Pos locateSub(const std::string& label, int line, int col) {
    auto& table = currentSubs();
    if (auto it = table.find(label); it != table.end()) return it->second;
    if (scanSub(label)) return currentSubs().at(label);
    const std::string path = findSubFile(label);
    if (path.empty() && (label.empty() || std::isdigit(static_cast<unsigned char>(label[0]))))
      fail("unknown subroutine o" + label + " called", line, col);
    if (path.empty()) {
      std::string where = "the program's folder";
      for (const std::string& d : opts.subroutinePath) where += ", " + d;
      fail("unknown subroutine o" + label + " called (not defined in this file; no " +
               subFileName(label) + " in " + where + "; see --subroutine-path)",
           line, col);
    }
    auto sf = std::make_unique<SubFile>();
    sf->path = path;
    sf->in.open(path, std::ios::binary);
    if (!sf->in) fail("cannot open subroutine file " + path, line, col);
    sf->reader = std::make_unique<LineReader>(sf->in, sf->path);
    subFiles.push_back(std::move(sf));
    reader = subFiles.back()->reader.get();
    file = subFiles.back()->path;
    if (!scanSub(label)) fail("subroutine file does not define o<" + label + "> sub", 0, 0);
    return currentSubs().at(label);
  }

  void oword(Block& b) {
    const OWord& o = b.oword;
    const int L = b.line;
    switch (o.keyword) {
      case OKeyword::Sub:
        currentSubs()[o.label] = reader->tell();
        startSkip(SkipMode::ToEnd, o.label, OKeyword::EndSub);
        return;
      case OKeyword::EndSub:
      case OKeyword::Return: {
        if (frames.empty()) {
          if (o.keyword == OKeyword::EndSub) return;  // a definition's end seen in the flow
          fail("return outside a subroutine", L, o.col);
        }
        if (o.hasValue) {
          globals["_VALUE"] = o.value;
          globals["_VALUE_RETURNED"] = 1.0;
        }
        Frame& f = frames.back();
        for (int i = 0; i < 30; ++i) params[size_t(i + 1)] = f.saved[size_t(i)];
        ctrls.resize(f.ctrlDepth);
        const Pos ret = f.returnPos;
        const size_t depth = f.fileDepth;
        frames.pop_back();
        closeSubFiles(depth);  // back in the caller's file
        reader->seek(ret);
        return;
      }
      case OKeyword::Call: {
        if (frames.size() >= size_t(kMaxCallDepth)) fail("subroutine calls nested too deep", L, o.col);
        Frame f;
        f.returnPos = reader->tell();
        f.fileDepth = subFiles.size();
        const Pos target = locateSub(o.label, L, o.col);
        for (int i = 0; i < 30; ++i) {
          f.saved[size_t(i)] = params[size_t(i + 1)];
          params[size_t(i + 1)] = size_t(i) < o.args.size() ? o.args[size_t(i)] : 0.0;
        }
        f.ctrlDepth = ctrls.size();
        globals["_VALUE_RETURNED"] = 0.0;
        frames.push_back(std::move(f));
        reader->seek(target);
        return;
      }
      case OKeyword::If:
        if (!o.hasValue) fail("if needs a [condition]", L, o.col);
        ctrls.push_back(Ctrl{CtrlKind::If, o.label, {}, 0, o.value != 0.0});
        if (o.value == 0.0) startSkip(SkipMode::If, o.label, OKeyword::EndIf);
        return;
      case OKeyword::ElseIf:
      case OKeyword::Else:
        if (ctrls.empty() || ctrls.back().kind != CtrlKind::If || ctrls.back().label != o.label)
          fail("else/elseif without a matching if", L, o.col);
        startSkip(SkipMode::ToEnd, o.label, OKeyword::EndIf);
        ctrls.pop_back();
        return;
      case OKeyword::EndIf:
        if (ctrls.empty() || ctrls.back().kind != CtrlKind::If || ctrls.back().label != o.label)
          fail("endif without a matching if", L, o.col);
        ctrls.pop_back();
        return;
      case OKeyword::Do:
        ctrls.push_back(Ctrl{CtrlKind::Do, o.label, lineStart, 0, false});
        return;
      case OKeyword::While: {
        if (!o.hasValue) fail("while needs a [condition]", L, o.col);
        if (!ctrls.empty() && ctrls.back().kind == CtrlKind::Do && ctrls.back().label == o.label) {
          const Pos doPos = ctrls.back().pos;
          ctrls.pop_back();
          if (o.value != 0.0) loopBack(doPos, L, o.col);
          return;
        }
        if (o.value != 0.0) ctrls.push_back(Ctrl{CtrlKind::While, o.label, lineStart, 0, false});
        else startSkip(SkipMode::ToEnd, o.label, OKeyword::EndWhile);
        return;
      }
      case OKeyword::EndWhile: {
        if (ctrls.empty() || ctrls.back().kind != CtrlKind::While || ctrls.back().label != o.label)
          fail("endwhile without a matching while", L, o.col);
        const Pos p = ctrls.back().pos;
        ctrls.pop_back();
        loopBack(p, L, o.col);
        return;
      }
      case OKeyword::Repeat: {
        if (!o.hasValue) fail("repeat needs a [count]", L, o.col);
        // Clamped: the count only has to exceed the loop limit to end with its error.
        const int n = o.value > 1e9 ? 1'000'000'000 : o.value > 0 ? int(std::llround(o.value)) : 0;
        if (n <= 0) startSkip(SkipMode::ToEnd, o.label, OKeyword::EndRepeat);
        else ctrls.push_back(Ctrl{CtrlKind::Repeat, o.label, reader->tell(), n, false});
        return;
      }
      case OKeyword::EndRepeat: {
        if (ctrls.empty() || ctrls.back().kind != CtrlKind::Repeat || ctrls.back().label != o.label)
          fail("endrepeat without a matching repeat", L, o.col);
        Ctrl& c = ctrls.back();
        if (--c.count > 0) loopBack(c.pos, L, o.col);
        else ctrls.pop_back();
        return;
      }
      case OKeyword::Break:
      case OKeyword::Continue: {
        Ctrl* c = findLoop(o.label);
        if (!c) fail("break/continue outside a loop o" + o.label, L, o.col);
        const Ctrl loop = *c;
        ctrls.resize(size_t(c - ctrls.data()));
        if (o.keyword == OKeyword::Break) {
          const OKeyword until = loop.kind == CtrlKind::While ? OKeyword::EndWhile
                                 : loop.kind == CtrlKind::Repeat ? OKeyword::EndRepeat
                                                                 : OKeyword::While;
          startSkip(SkipMode::ToEnd, o.label, until);
        } else if (loop.kind == CtrlKind::Repeat) {
          if (loop.count - 1 > 0) {
            ctrls.push_back(loop);
            ctrls.back().count--;
            loopBack(loop.pos, L, o.col);
          } else {
            startSkip(SkipMode::ToEnd, o.label, OKeyword::EndRepeat);
          }
        } else {
          loopBack(loop.pos, L, o.col);
        }
        return;
      }
    }
  }

  Pos lineStart;
  uint64_t loopIterations = 0;

  // Every word finite and in range; E (a 3D printer's extruder word) has no use in milling.
  void checkWordRanges(const Block& b) const {
    const int L = b.line;
    for (int i = 0; i < 28; ++i) {
      if (!((b.has >> i) & 1u)) continue;
      const char c = i < 26 ? char('A' + i) : i == 26 ? '@' : '^';
      const double v = b.value[size_t(i)];
      // (the number is formatted only for the message: snprintf per word was a third of the
      // interpretation time)
      const auto num = [v] {
        char t[32];
        std::snprintf(t, sizeof t, "%g", v);
        return std::string(t);
      };
      if (!(std::fabs(v) <= kMaxWordValue))
        fail(std::string(1, c) + " value " + num() + " is out of range", L, b.col[size_t(i)]);
      if (std::strchr("XYZIJKR@", c) && !(std::fabs(v) * toMm <= kMaxCoordMm))
        fail(std::string(1, c) + " value " + num() + (inch ? " in" : " mm") +
                 " is out of range (more than 1 km)",
             L, b.col[size_t(i)]);
    }
    if (b.hasWord('E'))
      fail("E word with no G70, G76, M66, M67 or M68 to use it (an extruder word? this reads "
           "milling programs)",
           L, b.wordCol('E'));
    if (b.hasWord('F') && b.word('F') < 0) fail("negative F word used", L, b.wordCol('F'));
    if (b.hasWord('S') && b.word('S') < 0) fail("negative spindle speed used", L, b.wordCol('S'));
    if (b.hasWord('T') && b.word('T') < 0) fail("negative tool number used", L, b.wordCol('T'));
  }

  // A jump back to the start of a loop body; counts iterations so an endless loop fails.
  void loopBack(const Pos& p, int line, int col) {
    if (++loopIterations > opts.maxLoopIterations)
      fail("more than " + std::to_string(opts.maxLoopIterations) +
               " o-word loop iterations: an endless loop?",
           line, col);
    reader->seek(p);
  }

  void run(std::istream& in, const std::string& fileName, MoveSink& s) {
    file = fileName;
    mainFile = fileName;
    LineReader r(in, mainFile);
    reader = &r;
    mainReader = &r;
    subFiles.clear();
    sink = &s;
    inch = opts.defaultUnits == Units::Inch;
    toMm = inch ? kMmPerInch : 1.0;
    motion = opts.dialect == Dialect::LinuxCNC ? 800 : 0;
    motionBeforeCycle = 0;
    pos = opts.startPosition;
    machine = pos;
    bc = machineBC = bcTarget = Vec2d::Zero();
    firstMotion = true;
    firstSent = true;
    comp.reset();
    compOut.clear();
    arcNotAllowed = false;
    cycleIlValid = false;
    ended = false;
    percentCount = 0;
    skip = SkipMode::None;
    ctrls.clear();
    frames.clear();
    subs.clear();  // positions belong to the previous stream
    params[5220] = 1;
    std::string_view text;
    int lineNo = 0;
    while (!ended && reader->next(text, lineNo, lineStart)) {
      ++linesRead;
      if ((linesRead & 4095) == 0 && cancelRequested()) throw CancelledError();
      lexer.lex(text, file, lineNo, lexed);
      if (lexed.percent) {
        if (++percentCount >= 2) break;
        continue;
      }
      if (skip != SkipMode::None) {
        // Only O-words matter while skipping; other lines are not evaluated (their parameters
        // may not exist yet, e.g. in a subroutine body read at its definition).
        if (isSkipTarget(lexed)) {
          parser.parse(lexed, file, lineNo, *this, block);
          skipLine(block);
        }
        continue;
      }
      if (lexed.blockDelete) continue;
      if (!lexed.comments.empty()) readComments(lexed);
      if (lexed.tokens.empty()) {
        if (!lexed.comments.empty()) headingComment(lineNo, lexed.comments.front());
        continue;
      }
      parser.parse(lexed, file, lineNo, *this, block);
      for (const ParamAssign& a : block.assigns) assign(a);
      if (block.oword.present) {
        oword(block);
        continue;
      }
      if (block.hasWord('O')) {
        if (opts.dialect != Dialect::Fanuc && !warnedONumber) {
          warnedONumber = true;
          warn("O program number ignored", lineNo, block.wordCol('O'));
        }
        continue;
      }
      execute(block);
    }
    if (skip != SkipMode::None) fail("file ended inside o" + skipLabel + " (missing end)", lineNo);
    if (!subFiles.empty()) fail("subroutine file ended before its endsub", lineNo);
    comp.flush(pos, lineNo, compOut);  // a program without M2 still ends its last move
    drainComp();
    if (!ended && percentCount < 2)
      warn("program has no end (M2/M30) or closing %", lineNo);
    resolveHeaderTools();
    subFiles.clear();
    reader = nullptr;
    mainReader = nullptr;
  }
};

Interpreter::Interpreter(InterpreterOptions opts)
    : impl_(std::make_unique<Impl>(std::move(opts))) {}
Interpreter::~Interpreter() = default;
Interpreter::Interpreter(Interpreter&&) noexcept = default;
Interpreter& Interpreter::operator=(Interpreter&&) noexcept = default;

void Interpreter::run(std::istream& in, const std::string& fileName, MoveSink& sink) {
  impl_->run(in, fileName, sink);
}

void Interpreter::runFile(const std::string& path, MoveSink& sink) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw InputError("G-code path is a directory, not a file", SourceLocation{path, 0, 0});
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot open G-code file", SourceLocation{path, 0, 0});
  // A 0-byte file is no program (a failed download or export), not one with nothing to do.
  if (in.peek() == std::char_traits<char>::eof())
    throw InputError("G-code file is empty", SourceLocation{path, 0, 0});
  impl_->run(in, path, sink);
}

const std::map<int, ToolDef>& Interpreter::headerTools() const { return impl_->headerTools; }
std::optional<Aabb> Interpreter::headerStock() const {
  return stockBox(impl_->stockComment, impl_->inch ? kMmPerInch : 1.0);
}
const std::vector<Diagnostic>& Interpreter::warnings() const { return impl_->warnings; }
size_t Interpreter::linesRead() const { return impl_->linesRead; }

MoveList interpretFile(const std::string& path, const InterpreterOptions& opts) {
  Interpreter interp(opts);
  MoveCollector c;
  interp.runFile(path, c);
  return std::move(c.moves);
}

MoveList interpretString(const std::string& text, const InterpreterOptions& opts) {
  Interpreter interp(opts);
  MoveCollector c;
  std::istringstream in(text);
  interp.run(in, "<string>", c);
  return std::move(c.moves);
}

}  // namespace voxcam::gcode
