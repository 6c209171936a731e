#include "planner/relief/relief_link.h"

#include <algorithm>

namespace voxcam::relief {

using gcode::PointKind;
using gcode::ToolpathPoint;

Vec4d reliefMachinePoint(const Vec3d& p, const LinkSpec& s) {
  if (!s.cylinder) return Vec4d(p.x(), p.y(), p.z(), 0.0);
  return Vec4d(p.x(), 0.0, p.z(), radToDeg(p.y() / s.radius));
}

void zigzag(std::vector<std::vector<Vec3d>>& passes) {
  for (size_t k = 1; k < passes.size(); k += 2) std::reverse(passes[k].begin(), passes[k].end());
}

std::vector<ToolpathPoint> linkReliefPasses(const std::vector<std::vector<Vec3d>>& passes,
                                            const LinkSpec& s) {
  std::vector<ToolpathPoint> out;
  const double clear = s.top + s.clearance;
  auto emit = [&](Vec4d q, PointKind k) {
    ToolpathPoint t;
    t.p = q;
    t.kind = k;
    out.push_back(t);
  };
  for (const auto& pass : passes) {
    if (pass.empty()) continue;
    Vec4d first = reliefMachinePoint(pass.front(), s);
    Vec4d above = first;
    above[2] = clear;
    emit(above, PointKind::Rapid);
    emit(first, PointKind::Plunge);
    for (size_t k = 1; k < pass.size(); ++k) emit(reliefMachinePoint(pass[k], s), PointKind::Feed);
    Vec4d up = reliefMachinePoint(pass.back(), s);
    up[2] = clear;
    emit(up, PointKind::Rapid);
  }
  return out;
}

}  // namespace voxcam::relief
