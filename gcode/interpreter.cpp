// RS-274/NGC interpreter: modal state machine with LinuxCNC semantics (order of execution
// within a block as in the LinuxCNC manual "G-code order of execution"; canned cycles as in
// LinuxCNC's interp_cycles.cc; arcs as in interp_arc.cc). Internal state is in mm, machine frame
// (work offsets applied), which is the frame of INTERFACES.md since all offsets start at zero.
#include "gcode/interpreter.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unordered_map>
#include <unordered_set>

#include "core/errors.h"
#include "core/progress.h"
#include "gcode/expression.h"
#include "gcode/lexer.h"
#include "gcode/parser.h"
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
  Vec4d pos = Vec4d::Zero();   // machine frame, mm / deg
  bool firstMotion = true;
  bool ended = false;
  int percentCount = 0;
  // Canned cycle memory (program units, raw)
  double cycleR = 0, cycleCC = 0, cycleQ = 0, cycleP = 0;
  std::vector<double> params = std::vector<double>(kNumParams, 0.0);
  std::unordered_map<std::string, double> globals;
  std::vector<Frame> frames;
  std::vector<Ctrl> ctrls;
  std::unordered_map<std::string, Pos> subs;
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
    else if (n == "_B" || n == "_C" || n == "_U" || n == "_V" || n == "_W") v = 0;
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

  // ---- motion output ----
  void emit(MoveKind kind, const Vec4d& to, int line, double feedMmMin) {
    Move m;
    m.kind = kind;
    m.line = line;
    m.from = pos;
    m.to = to;
    m.feed = kind == MoveKind::Rapid ? 0.0 : feedMmMin;
    m.inverseTime = inverseTime && kind != MoveKind::Rapid;
    m.tool = tool;
    m.spindle = spindleRpm * spindleDir;
    m.toolLengthOffset = tlo;
    m.fromUnknown = firstMotion;
    firstMotion = false;
    pos = to;
    sink->onMove(m);
  }
  double feedFor(double lengthMm, double angleDeg, int line, int col) {
    // LinuxCNC: a move that turns only A reads F in deg/min, unconverted by G20.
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
  static constexpr char kPolarR = kPolarDistanceLetter, kPolarA = kPolarAngleLetter;

  // End point of a motion from the axis words (find_ends), machine frame.
  Vec4d target(const Block& b, bool g53) const {
    Vec4d t = pos;
    const Vec4d off = offsets();
    if (b.hasWord(kPolarR) || b.hasWord(kPolarA)) {
      // LinuxCNC polar coordinates: @ distance and ^ angle (deg) from the XY origin (G90).
      const int col = b.hasWord(kPolarR) ? b.wordCol(kPolarR) : b.wordCol(kPolarA);
      if (b.hasWord('X') || b.hasWord('Y'))
        fail("cannot use polar coordinates (@ ^) with X or Y words", b.line, col);
      if (g53) fail("polar coordinates (@ ^) cannot be used with G53", b.line, col);
      // G91: the words add to the current point's polar distance and angle.
      const Vec4d p = programPos();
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
      if (g53) t[k] = v;
      else if (absolute) t[k] = v + off[k];
      else
        t[k] = pos[k] + v;
    }
    return t;
  }

  void execute(Block& b) {
    const int L = b.line;
    checkWordRanges(b);
    // Unsupported axes and words.
    for (char c : {'U', 'V', 'W'})
      if (b.hasWord(c)) fail(std::string(1, c) + " axis words are not supported", L, b.wordCol(c));
    for (char c : {'B', 'C'})
      if (b.hasWord(c) && b.word(c) != 0.0)
        fail("B/C axis motion is not supported", L, b.wordCol(c));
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
      sink->onDwell(L, b.word('P'));
    }
    // 15. plane
    if (int g = b.g[kGPlane]; g != kNoCode) {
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
    if (int g = b.g[kGCutterComp]; g != kNoCode && g != 400)
      fail("cutter radius compensation (G41/G42) is not supported", L, b.gCol[kGCutterComp]);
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
      static constexpr int kCodes[9] = {540, 550, 560, 570, 580, 590, 591, 592, 593};
      for (int i = 0; i < 9; ++i)
        if (kCodes[i] == g) coordSys = i + 1;
      params[5220] = coordSys;
    }
    // 20. path control: accepted, no effect on the path. 21. distance modes
    if (int g = b.g[kGDistance]; g != kNoCode) absolute = g == 900;
    if (int g = b.g[kGArcDistance]; g != kNoCode) arcAbsolute = g == 901;
    // 22. retract mode
    if (int g = b.g[kGRetract]; g != kNoCode) retractOldZ = g == 980;
    if (b.g[kGLatheDiameter] == 70)
      fail("G7 (lathe diameter mode) is not supported", L, b.gCol[kGLatheDiameter]);
    if (b.g[kGSpindleMode] == 960)
      fail("G96 (constant surface speed) is not supported", L, b.gCol[kGSpindleMode]);
    // 23. G28/G30, G10, G92
    bool axesUsed = false;
    bool g53 = false;
    switch (g0) {
      case kNoCode: case 40: break;
      case 530: g53 = true; break;
      case 100: g10(b); axesUsed = true; break;
      case 280: case 300: home(b, g0 == 280); axesUsed = true; break;
      case 281: case 301: {
        const int base = g0 == 281 ? 5161 : 5181;
        for (int k = 0; k < 4; ++k) params[size_t(base + k)] = pos[k];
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
    if (g53 && mv != 0 && mv != 10) fail("must use G0 or G1 with G53", L, b.gCol[kGNonModal]);
    if (g53 && !absolute) fail("cannot use G53 incremental", L, b.gCol[kGNonModal]);
    if (mv != kNoCode) doMotion(b, mv, mvCol, axes, g53);
    // 25. stop
    if (int m = b.m[kMStop]; m == 2 || m == 30) ended = true;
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
    if (b.hasWord('R') && b.word('R') != 0.0)
      fail("G10 L2 R (XY rotation) is not supported", L, b.wordCol('R'));
    const size_t base = size_t(5221 + 20 * (p - 1));
    const bool g92on = params[5210] != 0.0;
    for (int k = 0; k < 4; ++k) {
      if (!b.hasWord(kAxes[k])) continue;
      const double v = b.word(kAxes[k]) * scale(k);
      if (l == 2) {
        params[base + size_t(k)] = v;
      } else {
        params[base + size_t(k)] = pos[k] - v - (g92on ? params[size_t(5211 + k)] : 0.0);
      }
    }
  }

  void g92(Block& b, bool g52) {
    const size_t base = size_t(5221 + 20 * (coordSys - 1));
    const bool g92on = params[5210] != 0.0;
    for (int k = 0; k < 4; ++k) {
      if (!b.hasWord(kAxes[k])) {
        if (!g92on) params[size_t(5211 + k)] = 0.0;
        continue;
      }
      const double v = b.word(kAxes[k]) * scale(k);
      params[size_t(5211 + k)] = g52 ? v : pos[k] - params[base + size_t(k)] - v;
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
      if (none || b.hasWord(kAxes[k])) end[k] = params[size_t(base + k)];
    rapid(end, L);
  }

  void doMotion(Block& b, int mv, int mvCol, bool axes, bool g53) {
    const int L = b.line;
    // A motion G code on the line moves even without axis words (LinuxCNC emits the zero-length
    // move; G2/G3 with only I/J make a full circle).
    const bool explicitMotion = b.g[kGMotion] != kNoCode;
    switch (mv) {
      case 800:
        if (axes) fail("cannot use axis values with G80", L, mvCol);
        motion = 800;
        if (opts.dialect != Dialect::LinuxCNC) motion = motionBeforeCycle;
        return;
      case 0:
        motion = 0;
        motionBeforeCycle = 0;
        if (axes || explicitMotion) rapid(target(b, g53), L);
        return;
      case 10:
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
    const double sa = pos[ax.a], sb = pos[ax.b];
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
    Move m;
    m.kind = MoveKind::Arc;
    m.line = L;
    m.from = pos;
    m.to = end;
    m.center = pos.head<3>();
    m.center[ax.a] = ca;
    m.center[ax.b] = cb;
    m.plane = plane;
    m.cw = cw;
    m.turns = p - 1;
    m.inverseTime = inverseTime;
    if (inverseTime) {
      // Helix length: swept angle times radius, combined with the normal travel.
      double a0 = std::atan2(sb - cb, sa - ca), a1 = std::atan2(eb - cb, ea - ca);
      double sweep = cw ? a0 - a1 : a1 - a0;
      while (sweep <= 1e-12) sweep += 2 * kPi;
      sweep += 2 * kPi * (p - 1);
      const double r = std::hypot(sa - ca, sb - cb);
      const double len = std::hypot(sweep * r, end[ax.n] - pos[ax.n]);
      m.feed = inverseF * (len > 1e-12 ? len : std::fabs(end[3] - pos[3]));
    } else {
      m.feed = feed;
    }
    m.tool = tool;
    m.spindle = spindleRpm * spindleDir;
    m.toolLengthOffset = tlo;
    m.fromUnknown = firstMotion;
    firstMotion = false;
    pos = end;
    sink->onMove(m);
  }

  void cycle(Block& b, int mv, int mvCol) {
    const int L = b.line;
    if (firstMotion) resolveHeaderTools();
    if (feed <= 0.0) fail("cannot feed with zero feed rate", L, mvCol);
    if (inverseTime) fail("cannot use inverse time feed with canned cycles", L, mvCol);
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
    if (b.hasWord(kPolarR) || b.hasWord(kPolarA))
      fail("polar coordinates (@ ^) in canned cycles are not supported", L,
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
    const Vec4d off = offsets();
    const double k = toMm;
    double oldCC = pos[ax.n];
    double aa, bb, aaInc = 0, bbInc = 0, r, cc;
    if (absolute) {
      r = rRaw * k + off[ax.n];
      cc = ccRaw * k + off[ax.n];
      aa = b.hasWord(la) ? b.word(la) * k + off[ax.a] : pos[ax.a];
      bb = b.hasWord(lb) ? b.word(lb) * k + off[ax.b] : pos[ax.b];

    } else {
      aaInc = b.hasWord(la) ? b.word(la) * k : 0.0;
      bbInc = b.hasWord(lb) ? b.word(lb) * k : 0.0;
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
    if (oldCC < r) {
      rapid(at(pos[ax.a], pos[ax.b], r), L);
      oldCC = r;
    }
    const double clear = retractOldZ ? oldCC : r;
    const double delta = q * k;
    if ((mv == 730 || mv == 830) && !((r - cc) / delta <= kMaxPecks))
      fail("Q value gives more than 1000000 pecks per hole", L, b.hasWord('Q') ? b.wordCol('Q') : mvCol);
    for (int i = repeat; i > 0; --i) {
      aa += aaInc;
      bb += bbInc;
      rapid(at(aa, bb, oldCC), L);
      if (oldCC != r) rapid(at(aa, bb, r), L);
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
        case 850:
          cycleFeed(at(aa, bb, cc), L);
          cycleFeed(at(aa, bb, clear), L);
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
      oldCC = clear;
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

  void findSub(const std::string& label, int line, int col) {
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
        subs[lab] = reader->tell();
        if (lab == label) {
          reader->seek(back);
          return;
        }
      }
    }
    reader->seek(back);
    fail("unknown subroutine o" + label + " called", line, col);
  }

  void oword(Block& b) {
    const OWord& o = b.oword;
    const int L = b.line;
    switch (o.keyword) {
      case OKeyword::Sub:
        subs[o.label] = reader->tell();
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
        frames.pop_back();
        reader->seek(ret);
        return;
      }
      case OKeyword::Call: {
        if (frames.size() >= size_t(kMaxCallDepth)) fail("subroutine calls nested too deep", L, o.col);
        auto it = subs.find(o.label);
        if (it == subs.end()) {
          findSub(o.label, L, o.col);
          it = subs.find(o.label);
        }
        Frame f;
        for (int i = 0; i < 30; ++i) {
          f.saved[size_t(i)] = params[size_t(i + 1)];
          params[size_t(i + 1)] = size_t(i) < o.args.size() ? o.args[size_t(i)] : 0.0;
        }
        f.returnPos = reader->tell();
        f.ctrlDepth = ctrls.size();
        globals["_VALUE_RETURNED"] = 0.0;
        frames.push_back(std::move(f));
        reader->seek(it->second);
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
      char num[32];
      std::snprintf(num, sizeof num, "%g", v);
      if (!(std::fabs(v) <= kMaxWordValue))
        fail(std::string(1, c) + " value " + num + " is out of range", L, b.col[size_t(i)]);
      if (std::strchr("XYZIJKR@", c) && !(std::fabs(v) * toMm <= kMaxCoordMm))
        fail(std::string(1, c) + " value " + num + (inch ? " in" : " mm") +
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
    LineReader r(in, file);
    reader = &r;
    sink = &s;
    inch = opts.defaultUnits == Units::Inch;
    toMm = inch ? kMmPerInch : 1.0;
    motion = opts.dialect == Dialect::LinuxCNC ? 800 : 0;
    motionBeforeCycle = 0;
    pos = opts.startPosition;
    firstMotion = true;
    ended = false;
    percentCount = 0;
    skip = SkipMode::None;
    ctrls.clear();
    frames.clear();
    subs.clear();  // positions belong to the previous stream
    params[5220] = 1;
    std::string_view text;
    int lineNo = 0;
    while (!ended && r.next(text, lineNo, lineStart)) {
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
      if (lexed.tokens.empty()) continue;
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
    if (!ended && percentCount < 2)
      warn("program has no end (M2/M30) or closing %", lineNo);
    resolveHeaderTools();
    reader = nullptr;
  }
};

Interpreter::Interpreter(InterpreterOptions opts) : impl_(new Impl(std::move(opts))) {}
Interpreter::~Interpreter() { delete impl_; }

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
