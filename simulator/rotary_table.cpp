#include "simulator/rotary_table.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/errors.h"
#include "gcode/arc.h"

namespace voxcam::simulator {

RotaryAxis programRotaryAxis(const gcode::MoveList& moves) {
  int line[3] = {0, 0, 0};  // the first line turning A, B, C
  const char* name = "ABC";
  for (const gcode::Move& m : moves) {
    const bool turns[3] = {m.from[3] != 0.0 || m.to[3] != 0.0,
                           m.fromBC[0] != 0.0 || m.toBC[0] != 0.0,
                           m.fromBC[1] != 0.0 || m.toBC[1] != 0.0};
    for (int k = 0; k < 3; ++k)
      if (turns[k] && !line[k]) line[k] = m.line > 0 ? m.line : -1;
  }
  int first = -1, second = -1;
  for (int k = 0; k < 3; ++k) {
    if (!line[k]) continue;
    if (first < 0)
      first = k;
    else if (second < 0)
      second = k;
  }
  if (second >= 0) {
    std::string msg = "the program turns ";
    msg += name[first];
    msg += " (line ";
    msg += std::to_string(std::max(line[first], 0));
    msg += ") and ";
    msg += name[second];
    msg += " (line ";
    msg += std::to_string(std::max(line[second], 0));
    msg += "): several rotary axes are 5-axis work, which the simulator does not do yet";
    throw InputError(msg, SourceLocation{"", std::max(line[second], 0), 0});
  }
  return first == 0   ? RotaryAxis::A
         : first == 1 ? RotaryAxis::B
         : first == 2 ? RotaryAxis::C
                      : RotaryAxis::None;
}

double maxRadiusAboutZ(const gcode::MoveList& moves) {
  double r = 0;
  for (const gcode::Move& m : moves) {
    r = std::max({r, std::hypot(m.from[0], m.from[1]), std::hypot(m.to[0], m.to[1])});
    if (m.kind == gcode::MoveKind::Arc)  // an arc bulges up to its radius beyond its centre
      r = std::max(r, std::hypot(m.center[0], m.center[1]) + gcode::arcRadius(m));
  }
  return r;
}

namespace {

Vec4d onTable(const Vec4d& p, double cDeg) {
  const double c = degToRad(cDeg), cs = std::cos(c), sn = std::sin(c);
  return Vec4d(cs * p[0] - sn * p[1], sn * p[0] + cs * p[1], p[2], p[3]);
}

}  // namespace

gcode::MoveList foldRotaryTable(const gcode::MoveList& moves, double reach, double tolMm) {
  if (!(tolMm > 0)) throw UsageError("foldRotaryTable: tolerance must be > 0");
  const double step = std::sqrt(8.0 * tolMm / std::max(reach, tolMm));  // rad
  gcode::MoveList out;
  out.reserve(moves.size());
  for (const gcode::Move& m : moves) {
    const double c0 = m.fromBC[1], c1 = m.toBC[1];
    if (c0 == 0.0 && c1 == 0.0) {
      out.push_back(m);
      continue;
    }
    // The machine path as points with their parameter along the move (C is linear in it).
    std::vector<Vec4d> pts{m.from};
    if (m.kind == gcode::MoveKind::Arc) {
      for (const Vec4d& p : gcode::linearizeArc(m, 0.25 * tolMm)) pts.push_back(p);
    } else {
      pts.push_back(m.to);
    }
    const size_t segs = pts.size() - 1;
    gcode::Move piece = m;
    piece.kind = m.kind == gcode::MoveKind::Rapid ? gcode::MoveKind::Rapid : gcode::MoveKind::Feed;
    piece.fromBC = piece.toBC = Vec2d::Zero();
    bool first = true;
    Vec4d prev = onTable(m.from, c0);
    for (size_t s = 0; s < segs; ++s) {
      const double ca = c0 + (c1 - c0) * double(s) / double(segs);
      const double cb = c0 + (c1 - c0) * double(s + 1) / double(segs);
      const int n = std::max(1, int(std::ceil(std::abs(degToRad(cb - ca)) / step)));
      if (n > 10'000'000)
        throw ResourceError("a C move of line " + std::to_string(m.line) +
                            " needs more than 10^7 pieces");
      for (int k = 1; k <= n; ++k) {
        const double t = double(k) / n;
        const Vec4d p = pts[s] + t * (pts[s + 1] - pts[s]);
        const Vec4d w = onTable(p, ca + t * (cb - ca));
        piece.from = prev;
        piece.to = w;
        piece.fromUnknown = first && m.fromUnknown;
        first = false;
        out.push_back(piece);
        prev = w;
      }
    }
  }
  return out;
}

}  // namespace voxcam::simulator
