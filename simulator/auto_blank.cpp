#include "simulator/auto_blank.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/errors.h"
#include "core/units.h"
#include "gcode/arc.h"

namespace voxcam::simulator {

namespace {

// Enough points on an arc that its box is within 0.1 µm·R/… of the true one: the sagitta of a
// 1° step is R·(1 − cos 0.5°) ≈ 4e-5·R, far below a voxel for any real arc; plus the ends.
constexpr int kArcStepsPerTurn = 360;

std::string boxSpec(const Aabb& b) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "box:%.6g,%.6g,%.6g,%.6g,%.6g,%.6g", b.min.x(), b.min.y(),
                b.min.z(), b.max.x(), b.max.y(), b.max.z());
  return buf;
}

double toolRadius(const std::map<int, Cutter>& tools, int number) {
  if (auto it = tools.find(number); it != tools.end()) return it->second.radius();
  if (auto it = tools.find(-1); it != tools.end()) return it->second.radius();
  double r = 0;  // a tool the program names but no --tool defines: the largest one given
  for (const auto& [n, c] : tools) r = std::max(r, c.radius());
  return r;
}

}  // namespace

bool isAutoBlank(const std::string& blank) {
  return blank == "auto" || blank.rfind("auto:", 0) == 0;
}

double autoBlankMargin(const std::string& blank) {
  if (blank == "auto") return 1.0;
  const double m = parseNumber(blank.substr(5), "blank auto margin");
  if (!(m >= 0) || !std::isfinite(m))
    throw InputError("blank '" + blank + "': the margin must be a finite number >= 0 (mm)");
  return m;
}

AutoBlank resolveAutoBlank(const std::string& blank, const gcode::MoveList& moves,
                           const std::map<int, Cutter>& tools,
                           const std::optional<Aabb>& headerStock, const std::string& where) {
  AutoBlank r;
  const double margin = autoBlankMargin(blank);
  if (headerStock && !headerStock->empty()) {
    r.spec = boxSpec(*headerStock);
    r.source = "header";
    r.topZ = headerStock->max.z();
    return r;
  }
  Aabb cut;  // the tool's swept box over the cutting moves
  const gcode::Move* first = nullptr;
  for (const gcode::Move& m : moves) {
    if (m.kind == gcode::MoveKind::Rapid) continue;
    if (m.from[3] != m.to[3])
      throw InputError("blank auto: the program turns the A axis (line " + std::to_string(m.line) +
                           "); give the stock as cyl:x0,x1,radius",
                       where);
    if (m.fromBC[0] != 0.0 || m.toBC[0] != 0.0) {
      std::string msg = "blank auto: the program tilts the B axis (line ";
      msg += std::to_string(m.line);
      msg += "), so the tip's extents are not the stock's; give the stock as box:...";
      throw InputError(msg, where);
    }
    if (!first) first = &m;
    const double rad = toolRadius(tools, m.tool);
    auto add = [&](const Vec4d& p) {
      cut.extend(Vec3d(p[0] - rad, p[1] - rad, p[2]));
      cut.extend(Vec3d(p[0] + rad, p[1] + rad, p[2]));
    };
    add(m.from);
    add(m.to);
    if (m.kind == gcode::MoveKind::Arc) {
      const int steps =
          std::max(8, int(std::ceil(std::abs(gcode::arcSweep(m)) / (2 * kPi) * kArcStepsPerTurn)));
      for (int k = 1; k < steps; ++k) add(gcode::arcPointAt(m, double(k) / steps));
    }
  }
  if (!first) throw InputError("blank auto: the program has no cutting (feed or arc) move", where);
  r.topZ = first->from[2];
  r.entryLine = first->line;
  r.marginMm = margin;
  r.source = "toolpath";
  Aabb b;
  b.min = Vec3d(cut.min.x() - margin, cut.min.y() - margin, cut.min.z() - margin);
  b.max = Vec3d(cut.max.x() + margin, cut.max.y() + margin, r.topZ);
  if (!(b.max.z() > b.min.z()))
    throw InputError("blank auto: the first cutting move (line " + std::to_string(first->line) +
                         ") starts at the program's lowest cut; no stock lies below its entry",
                     where);
  r.spec = boxSpec(b);
  return r;
}

}  // namespace voxcam::simulator
