#include "planner/relief/relief_roughing.h"

#include <algorithm>
#include <cmath>

#include "core/errors.h"

namespace voxcam::relief {

std::vector<std::vector<Vec3d>> roughingLevels(const std::vector<std::vector<Vec3d>>& cl, int,
                                               const RoughingSpec& sp) {
  if (!(sp.stepdown > 0)) throw UsageError("roughing needs --stepdown > 0", "--stepdown");
  if (!(sp.allowance >= 0)) throw UsageError("allowance must not be negative", "--allowance");
  double lowest = kInf;
  for (const auto& p : cl)
    for (const auto& q : p) lowest = std::min(lowest, q.z() + sp.allowance);
  std::vector<std::vector<Vec3d>> out;
  if (!(lowest < sp.top - sp.minCut)) return out;
  const int levels = int(std::ceil((sp.top - lowest) / sp.stepdown - 1e-9));
  for (int k = 1; k <= levels; ++k) {
    const double prev = sp.top - (k - 1) * sp.stepdown;
    const double level = std::max(sp.top - k * sp.stepdown, lowest);
    bool reverse = false;
    for (const auto& pass : cl) {
      std::vector<std::vector<Vec3d>> runs;
      std::vector<Vec3d> run;
      for (const auto& q : pass) {
        const double z = q.z() + sp.allowance;
        if (z < prev - sp.minCut) {
          run.emplace_back(q.x(), q.y(), std::max(level, z));
        } else if (!run.empty()) {
          runs.push_back(std::move(run));
          run.clear();
        }
      }
      if (!run.empty()) runs.push_back(std::move(run));
      if (runs.empty()) continue;
      if (reverse) {
        std::reverse(runs.begin(), runs.end());
        for (auto& r : runs) std::reverse(r.begin(), r.end());
      }
      reverse = !reverse;
      for (auto& r : runs) out.push_back(std::move(r));
    }
  }
  return out;
}

}  // namespace voxcam::relief
