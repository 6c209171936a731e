#include "planner/roughing.h"

#include <algorithm>
#include <cmath>

#include "core/errors.h"
#include "core/progress.h"

namespace voxcam::planner {

namespace {

// Flattens template passes into one point list (for one batched drop) and back.
std::vector<Vec3d> flatten(const std::vector<TemplatePass>& t, std::vector<size_t>& starts) {
  starts.assign(1, 0);
  for (const auto& p : t) starts.push_back(starts.back() + p.pts.size());
  std::vector<Vec3d> pts(starts.back());
  parallelFor(int64_t(t.size()), [&](int64_t k) {
    Vec3d* o = pts.data() + starts[size_t(k)];
    for (const Vec2d& q : t[size_t(k)].pts) *o++ = Vec3d(q.x(), q.y(), 0.0);
  }, 16);
  return pts;
}

// [first, last) without the consecutive duplicates that snapping to the lattice can create.
std::vector<Vec3d> deduped(const Vec3d* first, const Vec3d* last) {
  std::vector<Vec3d> out;
  out.reserve(size_t(last - first));
  for (const Vec3d* p = first; p != last; ++p)
    if (out.empty() || (*p - out.back()).squaredNorm() > 1e-18) out.push_back(*p);
  return out;
}
void dedupe(std::vector<Vec3d>& pass) { pass = deduped(pass.data(), pass.data() + pass.size()); }

}  // namespace

std::vector<std::vector<Vec3d>> roughingPasses(const DropMap& partGrown, DropMap& stock,
                                               double floorZ, const RoughingOptions& opts,
                                               Backend backend,
                                               std::vector<double>* entryTops) {
  if (!(opts.stepdown > 0)) throw InputError("stepdown must be positive", "--stepdown");
  if (!(opts.stepover > 0)) throw InputError("rough stepover must be positive", "--rough-stepover");
  std::vector<std::vector<Vec3d>> out;
  const HeightMap start = stock.heightMap();
  const float top = start.maxValue();
  if (std::isnan(top)) return out;
  const Region region = materialRegion(start);
  RasterOptions ro;
  ro.angleDeg = opts.angleDeg;
  ro.interval = opts.stepover;
  ro.pointStep = opts.pointStep;
  ro.milling = opts.milling;
  const std::vector<TemplatePass> tmpl = rasterTemplate(region, ro);
  std::vector<size_t> starts;
  const std::vector<Vec3d> flat = flatten(tmpl, starts);
  // Gouge-free heights do not depend on the level: drop once.
  std::vector<Vec3d> base = flat;
  DropRequest req;
  req.part = &partGrown;
  req.floorZ = floorZ;
  dropPoints(req, base, backend);
  const int levels = std::max(1, int(std::ceil((double(top) - floorZ) / opts.stepdown - 1e-9)));
  Progress progress("roughing", uint64_t(levels));
  std::vector<Vec3d> pts(base.size());
  std::vector<float> stockZ(base.size());
  for (int l = 1; l <= levels; ++l) {
    const double level = std::max(floorZ, double(top) - l * opts.stepdown);
    const detail::DropView sv = stock.view();
    parallelFor(
        int64_t(base.size()),
        [&](int64_t n) {
          pts[size_t(n)] = Vec3d(base[size_t(n)].x(), base[size_t(n)].y(),
                                 std::max(base[size_t(n)].z(), level));
          long long a, b;
          stock.latticeOf(pts[size_t(n)].x(), pts[size_t(n)].y(), a, b);
          stockZ[size_t(n)] = detail::dropZ(sv, a, b);
        },
        256);
    std::vector<std::vector<Vec3d>> levelPasses;
    for (size_t t = 0; t + 1 < starts.size(); ++t) {
      std::vector<Vec3d> cur;
      for (size_t n = starts[t]; n < starts[t + 1]; ++n) {
        // The cutter at pts[n] removes stock when the stock's touching height is above the tip.
        const bool cuts = stockZ[n] > 0.5f * detail::kNoMaterial && stockZ[n] > pts[n].z() + opts.minCut;
        if (cuts) {
          // Before this level's stamping the stock can only be higher than when the pass is cut,
          // so an entry above this height never rapids into material.
          if (cur.empty() && entryTops) entryTops->push_back(stockZ[n]);
          cur.push_back(pts[n]);
        } else if (!cur.empty()) {
          levelPasses.push_back(std::move(cur));
          cur.clear();
        }
      }
      if (!cur.empty()) levelPasses.push_back(std::move(cur));
    }
    for (auto& p : levelPasses) {
      dedupe(p);
      stampPoints(stock, p, backend);
      out.push_back(std::move(p));
    }
    progress.tick();
  }
  return out;
}

std::vector<std::vector<Vec3d>> finishingPasses(const DropMap& part, const DropMap* stock,
                                                const Region& region, double floorZ,
                                                const FinishingOptions& opts, Backend backend) {
  RasterOptions ro;
  ro.angleDeg = opts.angleDeg;
  ro.interval = opts.interval;
  ro.pointStep = opts.pointStep;
  ro.milling = opts.milling;
  const std::vector<TemplatePass> tmpl = rasterTemplate(region, ro);
  std::vector<size_t> starts;
  std::vector<Vec3d> pts = flatten(tmpl, starts);
  DropRequest req;
  req.part = &part;
  req.floorZ = floorZ;
  if (stock && std::isfinite(opts.maxDepth)) {
    req.blank = stock;
    req.depthOfCut = opts.maxDepth;
  }
  dropPoints(req, pts, backend);
  std::vector<std::vector<Vec3d>> out(tmpl.size());
  parallelFor(int64_t(tmpl.size()), [&](int64_t tt) {
    const size_t t = size_t(tt);
    out[t] = deduped(pts.data() + starts[t], pts.data() + starts[t + 1]);
  }, 16);
  out.erase(std::remove_if(out.begin(), out.end(), [](const auto& p) { return p.empty(); }),
            out.end());
  return out;
}

}  // namespace voxcam::planner
