#include "planner/linking.h"

#include <algorithm>
#include <cmath>

#include "core/errors.h"
#include "core/parallel.h"

namespace voxcam::planner {

using gcode::PointKind;
using gcode::ToolpathPoint;

size_t staircaseSteepSteps(std::vector<Vec3d>& pts, double maxSlope) {
  if (pts.size() < 2) return 0;
  std::vector<Vec3d> out;
  out.reserve(pts.size() + 16);
  out.push_back(pts[0]);
  size_t added = 0;
  for (size_t i = 1; i < pts.size(); ++i) {
    const Vec3d& a = pts[i - 1];
    const Vec3d& b = pts[i];
    const double dz = b.z() - a.z(), dxy = (b.head<2>() - a.head<2>()).norm();
    if (std::abs(dz) > 1e-6 && std::abs(dz) > maxSlope * dxy && dxy > 0) {
      out.push_back(dz > 0 ? Vec3d(a.x(), a.y(), b.z()) : Vec3d(b.x(), b.y(), a.z()));
      ++added;
    }
    out.push_back(b);
  }
  pts.swap(out);
  return added;
}

size_t removeCollinear(std::vector<Vec3d>& pts, double tol) {
  if (pts.size() < 3 || !(tol > 0)) return 0;
  constexpr size_t kWindow = 512;  // bounds the work per kept point
  std::vector<Vec3d> out;
  out.reserve(pts.size());
  out.push_back(pts[0]);
  size_t anchor = 0;
  while (anchor + 1 < pts.size()) {
    size_t best = anchor + 1;
    for (size_t j = anchor + 2; j < pts.size() && j - anchor <= kWindow; ++j) {
      const Vec3d a = pts[anchor], b = pts[j], ab = b - a;
      const double len2 = ab.squaredNorm();
      bool ok = len2 > 0;
      for (size_t k = anchor + 1; k < j && ok; ++k) {
        const Vec3d ap = pts[k] - a;
        const double t = std::clamp(ap.dot(ab) / len2, 0.0, 1.0);
        const Vec3d q = a + t * ab;
        if ((pts[k] - q).norm() > tol) ok = false;
        // The chord's height over the removed point's xy must not be below it.
        const Vec2d abxy = ab.head<2>();
        const double l2 = abxy.squaredNorm();
        if (l2 > 0) {
          const double s = std::clamp(ap.head<2>().dot(abxy) / l2, 0.0, 1.0);
          if (a.z() + s * ab.z() < pts[k].z() - 1e-9) ok = false;
        }
      }
      if (!ok) break;
      best = j;
    }
    out.push_back(pts[best]);
    anchor = best;
  }
  const size_t removed = pts.size() - out.size();
  pts.swap(out);
  return removed;
}

bool straightMoveClear(const DropRequest& drop, const Vec3d& a, const Vec3d& b,
                       const MeshDrop* mesh) {
  const double step = drop.part->latticeStep();
  const double len = (b - a).head<2>().norm();
  const int n = std::max(1, int(std::ceil(len / step)));
  std::vector<Vec3d> probe;
  probe.reserve(size_t(n) + 1);
  for (int k = 0; k <= n; ++k) probe.push_back(a + (b - a) * (double(k) / n));
  std::vector<Vec3d> dropped = probe;
  // Probes snap to the lattice: compare each against the line at its own snapped xy.
  dropPoints(drop, dropped, Backend::Cpu);
  for (size_t k = 0; k < probe.size(); ++k) {
    const Vec2d q = dropped[k].head<2>();
    const Vec2d ab = (b - a).head<2>();
    const double s = ab.squaredNorm() > 0 ? std::clamp((q - a.head<2>()).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
    if (a.z() + s * (b.z() - a.z()) < dropped[k].z() - 1e-6) return false;
  }
  if (mesh)
    for (const Vec3d& p : probe)
      if (mesh->dropZ(p.x(), p.y(), p.z()) > p.z() + 1e-6) return false;
  return true;
}

std::vector<ToolpathPoint> linkPasses(const std::vector<std::vector<Vec3d>>& passes,
                                      const DropRequest& drop, const DropMap* stock,
                                      const LinkOptions& opts,
                                      const std::vector<double>* entryTops) {
  // Each link depends only on the pass before it (its last point) and the pass itself, so the
  // links are decided on all threads (their probes and mesh drops were most of a million-point
  // finish's linking), then the points are written in parallel at precomputed offsets.
  std::vector<size_t> used;  // the non-empty passes, in order
  for (size_t pi = 0; pi < passes.size(); ++pi)
    if (!passes[pi].empty()) used.push_back(pi);
  struct Link {
    bool connected = false;  // stays down from the previous pass (a Feed to the first point)
    Vec3d start = Vec3d::Zero();  // otherwise: the entry (plunge or ramp start) at approach z
  };
  std::vector<Link> links(used.size());
  parallelFor(int64_t(used.size()), [&](int64_t q) {
    const size_t pi = used[size_t(q)];
    const auto& pass = passes[pi];
    const Vec3d first = pass.front();
    Link& l = links[size_t(q)];
    if (q > 0) {
      const Vec3d last = passes[used[size_t(q) - 1]].back();
      const double gap = (first - last).head<2>().norm();
      l.connected = gap <= opts.maxStayDown && straightMoveClear(drop, last, first, opts.mesh);
    }
    if (l.connected) return;
    double top = first.z();
    if (entryTops && pi < entryTops->size()) {
      top = std::max(top, (*entryTops)[pi]);
    } else if (stock) {
      long long a, b;
      stock->latticeOf(first.x(), first.y(), a, b);
      const float s = stock->dropAt(a, b);
      if (s > 0.5f * detail::kNoMaterial) top = std::max(top, double(s));
    }
    const double approach = std::min(opts.safeZ, top + opts.clearance);
    l.start = Vec3d(first.x(), first.y(), approach);
    // Ramp backwards along the pass's first direction when the ramp line is clear.
    if (opts.rampAngleDeg > 0 && pass.size() > 1 && approach > first.z()) {
      Vec2d d = (pass[1] - pass[0]).head<2>();
      if (d.norm() > 0) {
        d.normalize();
        const double L = (approach - first.z()) / std::tan(degToRad(opts.rampAngleDeg));
        const Vec3d s(first.x() - L * d.x(), first.y() - L * d.y(), approach);
        if (straightMoveClear(drop, s, first, opts.mesh)) l.start = s;
      }
    }
  }, 1);

  // A retract leaves the cut at feed until the tool is clear of the stock at that place (the
  // stock's drop there, or the pass's own entry top, plus the clearance), then rapids to the safe
  // height: a straight rapid up from a finishing pass on a steep flank would rub the allowance
  // still standing above it (a "rapid" collision, simulator/collision.h).
  const auto retractTop = [&](size_t q) {
    const size_t pi = used[q];
    const Vec3d last = passes[pi].back();
    double top = last.z();
    if (entryTops && pi < entryTops->size()) top = std::max(top, (*entryTops)[pi]);
    if (stock) {
      long long a, b;
      stock->latticeOf(last.x(), last.y(), a, b);
      const float s = stock->dropAt(a, b);
      if (s > 0.5f * detail::kNoMaterial) top = std::max(top, double(s));
    }
    return std::min(opts.safeZ, top + opts.clearance);
  };
  // Points per pass: after the first, a Feed (connected) or a retract (feed up, rapid up); an
  // entry (rapid over, rapid down, plunge) unless connected; the pass's other points. A final
  // retract.
  std::vector<size_t> at(used.size() + 1, 0);
  for (size_t q = 0; q < used.size(); ++q)
    at[q + 1] = at[q] + (q > 0 ? (links[q].connected ? 1 : 2) : 0) +
                (links[q].connected ? 0 : 3) + passes[used[q]].size() - 1;
  std::vector<ToolpathPoint> out(at.back() + (used.empty() ? 0 : 2));
  const auto put = [](ToolpathPoint* o, const Vec3d& p, PointKind k) {
    o->p = Vec4d(p.x(), p.y(), p.z(), 0.0);
    o->kind = k;
    return o + 1;
  };
  parallelFor(int64_t(used.size()), [&](int64_t qq) {
    const size_t q = size_t(qq);
    const auto& pass = passes[used[q]];
    const Link& l = links[q];
    ToolpathPoint* o = out.data() + at[q];
    if (q > 0) {
      const Vec3d last = passes[used[q - 1]].back();
      if (l.connected) {
        o = put(o, pass.front(), PointKind::Feed);
      } else {
        o = put(o, Vec3d(last.x(), last.y(), retractTop(q - 1)), PointKind::Plunge);
        o = put(o, Vec3d(last.x(), last.y(), opts.safeZ), PointKind::Rapid);
      }
    }
    if (!l.connected) {
      o = put(o, Vec3d(l.start.x(), l.start.y(), opts.safeZ), PointKind::Rapid);
      o = put(o, l.start, PointKind::Rapid);
      o = put(o, pass.front(), PointKind::Plunge);
    }
    for (size_t k = 1; k < pass.size(); ++k) o = put(o, pass[k], PointKind::Feed);
  }, 16);
  if (!used.empty()) {
    const Vec3d last = passes[used.back()].back();
    ToolpathPoint* o = out.data() + out.size() - 2;
    o = put(o, Vec3d(last.x(), last.y(), retractTop(used.size() - 1)), PointKind::Plunge);
    put(o, Vec3d(last.x(), last.y(), opts.safeZ), PointKind::Rapid);
  }
  return out;
}

}  // namespace voxcam::planner
