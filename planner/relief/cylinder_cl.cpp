#include "planner/relief/cylinder_cl.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "core/errors.h"
#include "planner/relief/span_edge.h"

namespace voxcam::relief {

WrapMode parseWrap(const std::string& s) {
  if (s == "paper") return WrapMode::Paper;
  if (s == "exact") return WrapMode::Exact;
  throw UsageError("unknown wrap '" + s + "' (expected paper or exact)", "--wrap");
}

double cylinderTipRadius(const FieldGrid& f, double R, const Cutter& cutter, double x, double s,
                         WrapMode mode, double shrink) {
  const double rt = cutter.radius() + shrink, rt2 = rt * rt;
  const double rhoMin = R + std::min(0.0, double(f.minZ()));
  double half;  // arc length either side of s that the footprint can reach
  if (mode == WrapMode::Paper) {
    half = rt;
  } else {
    const double dphi = rhoMin > rt ? std::asin(rt / rhoMin) : kPi / 2;
    half = R * dphi;
  }
  const int j0 = int(std::floor((s - half - f.v0) / f.sv)),
            j1 = int(std::ceil((s + half - f.v0) / f.sv));
  const int i0 = std::max(0, int(std::ceil((x - rt - f.x0) / f.sx - 1e-9)));
  const int i1 = std::min(f.nx - 1, int(std::floor((x + rt - f.x0) / f.sx + 1e-9)));
  double best = -kInf;
  for (int j = j0; j <= j1; ++j) {
    const double sj = f.v(j);
    const double ds = sj - s;
    const float* row = nullptr;  // null: the blank's radius R (outside a partial wrap)
    if (f.periodicV) {
      const int jj = ((j % f.nv) + f.nv) % f.nv;
      row = &f.z[size_t(f.nx) * size_t(jj)];
    } else if (j >= 0 && j < f.nv) {
      row = &f.z[size_t(f.nx) * size_t(j)];
    }
    double sn = 0, cs = 1;
    if (mode == WrapMode::Exact) {
      const double dphi = ds / R;
      if (std::abs(dphi) >= kPi / 2) continue;
      sn = std::sin(dphi);
      cs = std::cos(dphi);
    } else if (std::abs(ds) > rt) {
      continue;
    }
    for (int i = i0; i <= i1; ++i) {
      const double dx = f.x(i) - x;
      const double rho = R + (row ? double(row[i]) : 0.0);
      const double lat = mode == WrapMode::Exact ? rho * sn : ds;
      const double r2 = dx * dx + lat * lat;
      if (r2 > rt2) continue;
      const double h = cutter.heightAt(std::clamp(std::sqrt(r2) - shrink, 0.0, cutter.radius()));
      const double zt = rho * cs - h;
      if (zt > best) best = zt;
    }
  }
  return std::isfinite(best) ? best : R + f.minZ();
}

bool usesMeshDrop(const Cutter& cutter, WrapMode mode) {
  return mode == WrapMode::Exact && cutter.kind() == CutterKind::Ball;
}

std::vector<std::vector<Vec3d>> cylinderClPasses(const FieldGrid& f, double R, const Cutter& cutter,
                                                 const PassOptions& o, WrapMode mode,
                                                 const CylinderBallDrop* drop) {
  if (!(R > 0)) throw UsageError("cylinder radius must be positive", "--cylinder-radius");
  std::optional<CylinderBallDrop> own;
  if (usesMeshDrop(cutter, mode) && !drop) {
    own.emplace(cylinderSurface(f, R), cutter.radius());
    drop = &*own;
  }
  if (drop && std::abs(drop->radius() - cutter.radius()) > 1e-12)
    throw InternalError("cylinderClPasses: the mesh drop is for another ball");
  const bool alongU = o.dir == PassDir::U;
  std::vector<double> across;
  if (alongU) {
    across = passPositions(f.v0, f.vEnd(), o.stepover);
    if (f.periodicV) across.pop_back();  // s = 2πR is s = 0 again
  } else {
    across = passPositions(f.x0, f.xEnd(), o.stepover);
  }
  const int along = alongU ? f.nx : (f.periodicV ? f.nv + 1 : f.nv);
  // The stock beyond a partial wrap's arc (span_edge.h): the floor of both edge rays at s, per
  // pass (U) or per field row (V). A full wrap has no edge.
  const std::optional<CylinderEdge> edge =
      f.periodicV ? std::nullopt : std::optional<CylinderEdge>(std::in_place, cutter, R);
  const double H = f.vEnd() - f.v0;
  auto edgeFloor = [&](double s) {
    return edge ? std::max(edge->floor((s - f.v0) / R), edge->floor((f.v0 + H - s) / R)) : -kInf;
  };
  std::vector<double> floorAt(alongU ? across.size() : size_t(along));
  for (size_t k = 0; k < floorAt.size(); ++k)
    floorAt[k] = edgeFloor(alongU ? across[k] : f.v(int(k)));
  std::vector<std::vector<Vec3d>> passes(across.size(), std::vector<Vec3d>(size_t(along)));
  const int64_t total = int64_t(across.size()) * along;
  parallelFor(
      total,
      [&](int64_t n) {
        if (o.progress && !o.progress->step()) return;
        const size_t p = size_t(n / along);
        const int k = int(n % along);
        const double x = alongU ? f.x(k) : across[p];
        const double s = alongU ? across[p] : f.v(k);
        const double z =
            drop ? drop->tipRadius(x, s / R) : cylinderTipRadius(f, R, cutter, x, s, mode);
        passes[p][size_t(k)] = Vec3d(x, s, std::max(z, floorAt[alongU ? p : size_t(k)]));
      },
      256);
  if (o.progress) o.progress->check();
  // Moves along s between two points on the edge floor can dip under it where it bends (its corner
  // stretch, span_edge.h): both ends go up by the dip. (Along U the floor is constant.) Chord
  // thinning and the move refinement only raise moves above these, so the program keeps it.
  auto liftOverEdges = [&](std::vector<Vec3d>& pass) {
    if (!edge || alongU) return;
    for (size_t k = 0; k + 1 < pass.size(); ++k) {
      Vec3d& a = pass[k];
      Vec3d& b = pass[k + 1];
      if (std::max(floorAt[k], floorAt[k + 1]) <= std::min(a.z(), b.z())) continue;
      const double sa = a.y() - f.v0, sb = b.y() - f.v0;
      const double dip = std::max(edge->violation(sa / R, a.z(), sb / R, b.z()),
                                  edge->violation((H - sa) / R, a.z(), (H - sb) / R, b.z()));
      if (dip > 0) {
        a.z() += dip;
        b.z() += dip;
      }
    }
  };
  if (drop) {  // the moves are refined after thinning (refineCylinderPass)
    parallelFor(
        int64_t(passes.size()), [&](int64_t p) { liftOverEdges(passes[size_t(p)]); }, 4);
    return passes;
  }
  // Straight moves across jumps of the CL curve: raise the lower end to the bound of both ends
  // with the profile shrunk by one step (as flat_cl.cpp). In (x, s, Z) joint space the move is
  // linear, and every pose on it is within one step of both ends.
  const double step = alongU ? f.sx : f.sv;
  parallelFor(
      int64_t(passes.size()),
      [&](int64_t p) {
        auto& pass = passes[size_t(p)];
        for (size_t k = 0; k + 1 < pass.size(); ++k) {
          Vec3d& a = pass[k];
          Vec3d& b = pass[k + 1];
          if (std::abs(a.z() - b.z()) <= 0.5 * step) continue;
          const double bound = std::min(cylinderTipRadius(f, R, cutter, a.x(), a.y(), mode, step),
                                        cylinderTipRadius(f, R, cutter, b.x(), b.y(), mode, step));
          Vec3d& low = a.z() < b.z() ? a : b;
          if (low.z() < bound) low.z() = bound;
        }
        liftOverEdges(pass);
      },
      4);
  return passes;
}

}  // namespace voxcam::relief
