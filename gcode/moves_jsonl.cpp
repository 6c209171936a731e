#include "gcode/moves_jsonl.h"

#include <array>
#include <charconv>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <utility>
#include <vector>

#include "core/errors.h"
#include "core/file_io.h"
#include "gcode/number_format.h"

namespace voxcam::gcode {
namespace {

// Numbers with 6 decimals (a nanometre in mm; trailing zeros dropped, never "-0") through the
// post's integer fast path (number_format.h): several times faster than shortest round-trip,
// and exact for every coordinate a program writes. Non-finite values (none reach here: the
// interpreter refuses them) would print as null.
constexpr int kDecimals = 6;

void num(std::string& s, double v) {
  if (v == 0.0) {  // A, and every untouched axis: most numbers of a 3-axis program's lines
    s += '0';
    return;
  }
  if (!std::isfinite(v)) {
    s += "null";
    return;
  }
  char buf[kNumberBuffer];
  s.append(buf, formatNumber(buf, v, kDecimals, false));
}

void integer(std::string& s, long long v) {
  char buf[24];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  s.append(buf, r.ptr);
}

void vec(std::string& s, const double* v, int n) {
  s += '[';
  for (int i = 0; i < n; ++i) {
    if (i) s += ',';
    num(s, v[i]);
  }
  s += ']';
}

}  // namespace

namespace {

// `toCache`: where the text of m.to is kept; `fromCached`: m.from is the last m.to, whose text
// the cache holds (a program's moves are continuous: half the numbers need no formatting).
void appendMove(std::string& s, const Move& m, bool withBC, std::string* toCache,
                bool fromCached, std::pair<double, std::string>* feedCache = nullptr) {
  s += "{\"line\":";
  integer(s, m.line);
  s += m.kind == MoveKind::Rapid  ? ",\"kind\":\"rapid\",\"from\":"
       : m.kind == MoveKind::Feed ? ",\"kind\":\"feed\",\"from\":"
                                  : ",\"kind\":\"arc\",\"from\":";
  if (fromCached) s += *toCache;
  else vec(s, m.from.data(), 4);
  s += ",\"to\":";
  const size_t toStart = s.size();
  vec(s, m.to.data(), 4);
  if (toCache) toCache->assign(s, toStart, s.size() - toStart);
  if (withBC) {
    s += ",\"from_bc\":";
    vec(s, m.fromBC.data(), 2);
    s += ",\"to_bc\":";
    vec(s, m.toBC.data(), 2);
  }
  s += ",\"feed\":";
  if (feedCache && feedCache->first == m.feed && !feedCache->second.empty()) {
    s += feedCache->second;  // feeds change rarely
  } else {
    const size_t at = s.size();
    num(s, m.feed);
    if (feedCache) {
      feedCache->first = m.feed;
      feedCache->second.assign(s, at, s.size() - at);
    }
  }
  s += ",\"tool\":";
  integer(s, m.tool);
  if (m.kind == MoveKind::Arc) {
    s += ",\"center\":";
    vec(s, m.center.data(), 3);
    s += m.plane == Plane::XY   ? ",\"plane\":\"xy\""
         : m.plane == Plane::ZX ? ",\"plane\":\"zx\""
                                : ",\"plane\":\"yz\"";
    s += m.cw ? ",\"dir\":\"cw\",\"turns\":" : ",\"dir\":\"ccw\",\"turns\":";
    integer(s, m.turns);
  }
  s += "}\n";
}

}  // namespace

void appendMoveJsonl(std::string& s, const Move& m, bool withBC) {
  appendMove(s, m, withBC, nullptr, false);
}

void writeMoveJsonl(std::ostream& out, const Move& m, bool withBC) {
  thread_local std::string s;
  s.clear();
  appendMove(s, m, withBC, nullptr, false);
  out.write(s.data(), std::streamsize(s.size()));
}

JsonlMoveSink::JsonlMoveSink(std::ostream& out, bool withBC) : out_(out), withBC_(withBC) {
  buf_.reserve((size_t(1) << 20) + 4096);
}

void JsonlMoveSink::onMove(const Move& m) {
  // A move starts where the last one ended: its "from" is the last "to", already formatted.
  const bool cached = count_ > 0 && m.from == lastTo_;
  appendMove(buf_, m, withBC_, &lastToText_, cached, &feedText_);
  lastTo_ = m.to;
  ++count_;
  if (buf_.size() >= (size_t(1) << 20)) flush();
}

void JsonlMoveSink::flush() {
  if (buf_.empty()) return;
  out_.write(buf_.data(), std::streamsize(buf_.size()));
  buf_.clear();
}

namespace {

// Whether the text has a B or C letter outside comments (a cheap test before the pass that
// decides; letters of o<names>, #<params> and keywords only cost that pass).
constexpr auto kSpecialTable = [] {
  std::array<bool, 256> t{};
  for (unsigned char c : {'\n', '(', ')', ';', 'B', 'b', 'C', 'c'}) t[c] = true;
  return t;
}();
constexpr const std::array<bool, 256>& kSpecial = kSpecialTable;

bool mayHaveBC(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::vector<char> buf(size_t(1) << 20);
  bool paren = false, semi = false;
  while (in) {
    in.read(buf.data(), std::streamsize(buf.size()));
    const size_t n = size_t(in.gcount());
    for (size_t i = 0; i < n; ++i) {
      const unsigned char c = static_cast<unsigned char>(buf[i]);
      if (!kSpecial[c]) continue;  // most bytes: digits, X Y Z, spaces
      if (c == '\n') {
        paren = semi = false;
      } else if (semi) {
      } else if (paren) {
        if (c == ')') paren = false;
      } else if (c == '(') {
        paren = true;
      } else if (c == ';') {
        semi = true;
      } else if (c != ')') {
        return true;  // B, b, C, c
      }
    }
  }
  return false;
}

struct BCMotionSink : MoveSink {
  bool moves = false;
  void onMove(const Move& m) override { moves |= m.fromBC != m.toBC; }
};

}  // namespace

bool programMovesBC(const std::string& gcodePath, const InterpreterOptions& opts) {
  if (!mayHaveBC(gcodePath)) return false;
  InterpreterOptions quiet = opts;
  quiet.onWarning = [](const Diagnostic&) {};  // the writing pass reports them
  Interpreter interp(quiet);
  BCMotionSink sink;
  try {
    interp.runFile(gcodePath, sink);
  } catch (const InputError&) {
    // The writing pass reports the error; the moves before it decide.
  }
  return sink.moves;
}

size_t writeMovesJsonlFile(const std::string& gcodePath, const std::string& jsonlPath,
                           const InterpreterOptions& opts) {
  size_t count = 0;
  const bool withBC = programMovesBC(gcodePath, opts);
  writeFileAtomic(
      jsonlPath,
      [&](std::ostream& out) {
        Interpreter interp(opts);
        JsonlMoveSink sink(out, withBC);
        interp.runFile(gcodePath, sink);
        sink.flush();
        count = sink.count();
      },
      "moves file");
  return count;
}

}  // namespace voxcam::gcode
