#include "gcode/moves_jsonl.h"

#include <charconv>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "core/errors.h"
#include "core/file_io.h"

namespace voxcam::gcode {
namespace {

// Shortest round-trip decimal; "-0" printed as "0"; always valid JSON.
void num(std::string& s, double v) {
  if (v == 0.0) v = 0.0;
  if (!std::isfinite(v)) {
    s += "null";
    return;
  }
  char buf[32];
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

void writeMoveJsonl(std::ostream& out, const Move& m) {
  thread_local std::string s;
  s.clear();
  s += "{\"line\":";
  s += std::to_string(m.line);
  s += ",\"kind\":\"";
  s += m.kind == MoveKind::Rapid ? "rapid" : m.kind == MoveKind::Feed ? "feed" : "arc";
  s += "\",\"from\":";
  vec(s, m.from.data(), 4);
  s += ",\"to\":";
  vec(s, m.to.data(), 4);
  s += ",\"feed\":";
  num(s, m.feed);
  s += ",\"tool\":";
  s += std::to_string(m.tool);
  if (m.kind == MoveKind::Arc) {
    s += ",\"center\":";
    vec(s, m.center.data(), 3);
    s += ",\"plane\":\"";
    s += m.plane == Plane::XY ? "xy" : m.plane == Plane::ZX ? "zx" : "yz";
    s += "\",\"dir\":\"";
    s += m.cw ? "cw" : "ccw";
    s += "\",\"turns\":";
    s += std::to_string(m.turns);
  }
  s += "}\n";
  out.write(s.data(), std::streamsize(s.size()));
}

size_t writeMovesJsonlFile(const std::string& gcodePath, const std::string& jsonlPath,
                           const InterpreterOptions& opts) {
  size_t count = 0;
  writeFileAtomic(
      jsonlPath,
      [&](std::ostream& out) {
        Interpreter interp(opts);
        JsonlMoveSink sink(out);
        interp.runFile(gcodePath, sink);
        count = sink.count();
      },
      "moves file");
  return count;
}

}  // namespace voxcam::gcode
