#include "simulator/measure.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <numeric>
#include <stdexcept>
#include <unordered_map>

#include "core/blank_spec.h"
#include "core/errors.h"
#include "core/mesh_query.h"
#include "core/parallel.h"
#include "core/progress.h"
#include "simulator/measure_bvh.h"
#include "simulator/measure_impl.h"
#include "simulator/measure_stats.h"
#if defined(VOXCAM_HAVE_CUDA)
#include "simulator/measure_cuda.h"
#include "simulator/measure_post_cuda.h"
#endif
#include "simulator/removal.h"
#include "simulator/rotary_table.h"

namespace voxcam::simulator {

namespace {

using detail::forBlocks;
using detail::kStatBlk;
using detail::weightedSelect;
constexpr double kBig = 1e30;
constexpr int kChunk = detail::kMeasureChunk;  // primitives per culling chunk
using Chunk = detail::MeasureChunk;

// Per-thread scratch of one deviation query: the lists of measure_impl.h as vectors (the
// device's are fixed arrays; the host's never overflow).
struct Scratch {
  struct Moves {
    std::vector<uint32_t> m;
    bool* overflow = nullptr;
    void clear() { m.clear(); }
    int size() const { return int(m.size()); }
    uint32_t operator[](int i) const { return m[size_t(i)]; }
    bool contains(uint32_t x) const { return std::find(m.begin(), m.end(), x) != m.end(); }
    void push(uint32_t x) { m.push_back(x); }
  };
  struct List {  // (distance, index) pairs
    std::vector<std::pair<double, uint32_t>> v;
    void clear() { v.clear(); }
    int size() const { return int(v.size()); }
    double dAt(int i) const { return v[size_t(i)].first; }
    uint32_t pAt(int i) const { return v[size_t(i)].second; }
    void push(double d, uint32_t p) { v.emplace_back(d, p); }
    void sort() { std::sort(v.begin(), v.end()); }
  };
  bool overflow = false;
  Moves moves, nearP;
  List kept, ds;
  detail::V3 keptC{0, 0, 0};
};

Scratch& scratch() {
  thread_local Scratch s;
  return s;
}

// A non-analytic blank (mesh) through its SdfFn.
struct HostBlank {
  const SdfFn* f;
  double operator()(double x, double y, double z) const { return (*f)(Vec3d(x, y, z)); }
};

// The analytic blanks as SdfFn targets, so the measurer (and the kernel) can recover the shape.
struct BlankShapeFn {
  detail::BlankShape s;
  double operator()(const Vec3d& p) const { return s(p.x(), p.y(), p.z()); }
};

// Hash -> [0, 1) (splitmix64).
double hash01(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  x ^= x >> 31;
  return double(x >> 11) * (1.0 / 9007199254740992.0);
}

double frac(double x) { return x - std::floor(x); }

}  // namespace

namespace detail {

PartBvh buildPartBvh(const std::vector<double>& verts) {
  PartBvh out;
  const size_t n = verts.size() / 9;
  if (n == 0) return out;
  std::vector<uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  std::vector<double> cen(3 * n);
  for (size_t t = 0; t < n; ++t)
    for (int a = 0; a < 3; ++a)
      cen[3 * t + size_t(a)] =
          (verts[9 * t + size_t(a)] + verts[9 * t + 3 + size_t(a)] + verts[9 * t + 6 + size_t(a)]) /
          3;
  out.nodes.reserve(n / 2 + 2);
  // Depth first on an explicit stack: each job's node is allocated when it is taken, so a left
  // child (pushed last, taken right after its parent) lands at parent + 1; a right child patches
  // its index into the parent's `first`.
  struct Job {
    uint32_t first, count;
    int64_t rightOf;  // the parent whose right child this is; -1: a left child or the root
  };
  std::vector<Job> jobs{{0, uint32_t(n), -1}};
  while (!jobs.empty()) {
    const Job j = jobs.back();
    jobs.pop_back();
    const uint32_t self = uint32_t(out.nodes.size());
    out.nodes.emplace_back();
    if (j.rightOf >= 0) out.nodes[size_t(j.rightOf)].first = self;
    BvhNode nd{};
    double clo[3], chi[3];
    for (int a = 0; a < 3; ++a) {
      nd.lo[a] = clo[a] = kBig;
      nd.hi[a] = chi[a] = -kBig;
    }
    for (uint32_t k = j.first; k < j.first + j.count; ++k) {
      const size_t t = order[k];
      for (int a = 0; a < 3; ++a) {
        for (int c = 0; c < 3; ++c) {
          nd.lo[a] = std::min(nd.lo[a], verts[9 * t + 3 * size_t(c) + size_t(a)]);
          nd.hi[a] = std::max(nd.hi[a], verts[9 * t + 3 * size_t(c) + size_t(a)]);
        }
        clo[a] = std::min(clo[a], cen[3 * t + size_t(a)]);
        chi[a] = std::max(chi[a], cen[3 * t + size_t(a)]);
      }
    }
    if (j.count <= 4) {
      nd.first = j.first;
      nd.count = j.count;
      out.nodes[self] = nd;
      continue;
    }
    int axis = 0;
    for (int a = 1; a < 3; ++a)
      if (chi[a] - clo[a] > chi[axis] - clo[axis]) axis = a;
    const uint32_t half = j.count / 2;
    std::nth_element(order.begin() + j.first, order.begin() + j.first + half,
                     order.begin() + j.first + j.count, [&](uint32_t x, uint32_t y) {
                       const double cx = cen[3 * x + size_t(axis)], cy = cen[3 * y + size_t(axis)];
                       return cx < cy || (cx == cy && x < y);
                     });
    nd.count = 0;
    nd.first = 0;  // the right child's index, patched in when it is taken
    out.nodes[self] = nd;
    jobs.push_back({j.first + half, j.count - half, int64_t(self)});
    jobs.push_back({j.first, half, -1});
  }
  out.tri.resize(9 * n);
  for (size_t k = 0; k < n; ++k)
    for (int c = 0; c < 9; ++c)
      out.tri[9 * k + size_t(c)] = verts[9 * size_t(order[k]) + size_t(c)];
  return out;
}

}  // namespace detail

SdfFn blankSdf(const BlankSpec& b) {
  detail::BlankShape sh;
  switch (b.kind) {
    case BlankSpec::Box: {
      sh.kind = detail::kBlankBox;
      for (int a = 0; a < 3; ++a) {
        sh.c[a] = b.box.center()[a];
        sh.h[a] = 0.5 * b.box.size()[a];
      }
      return BlankShapeFn{sh};
    }
    case BlankSpec::Cylinder:
      sh.kind = detail::kBlankCylinder;
      sh.x0 = b.x0;
      sh.x1 = b.x1;
      sh.r = b.radius;
      return BlankShapeFn{sh};
    case BlankSpec::Mesh:
      break;
  }
  const Mesh m = loadMesh(b.meshPath);
  auto q = std::make_shared<MeshQuery>(m);
  return [q](const Vec3d& p) { return q->signedDistance(p); };
}

struct Measurer::Impl {
  const Stock& stock;
  const gcode::MoveList& moves;
  SdfFn blank;
  const Mesh& part;
  MeasureOptions opts;
  std::unique_ptr<MeshQuery> partQuery;
  std::map<int, Cutter> tools;
  std::vector<Cutter> cutters;  // per shape
  std::vector<ToolShape> shapes;
  std::vector<int> shapeOfMove;          // -1: the move cuts nothing
  std::vector<int64_t> lastMoveOfShape;  // per shape, the last move that uses it (-1: none)
  std::vector<CutPrimitive> prims;
  std::vector<uint32_t> chunkStart;  // per move, into chunks (size moves + 1)
  std::vector<Chunk> chunks;
  // Second level: groups of kChunk chunks (first/count index chunks), per move.
  std::vector<uint32_t> groupStart;  // per move, into groups (size moves + 1)
  std::vector<Chunk> groups;
  SdfGridView view;
  double v = 0, w = 0;
  double tMax = 0;  // longest ray march (the grid's diagonal)
  double rGather = 0, rPrune = 0, rClamp = 0, window = 0;
  double sweepTol = 0;
  double residualCheckFrom = 0;  // residuals above this are checked by correctResidual (mm)
  bool threeAxis = true;
  double poseFactor = 0.1;        // measurement pose budget relative to the voxel
  detail::BlankShape blankShape;  // kind kBlankOther: a mesh blank (host only)
  detail::MeasureView mview{};    // the shared evaluation's view of the data above
#if defined(VOXCAM_HAVE_CUDA)
  mutable std::mutex cudaMutex;
  mutable std::unique_ptr<detail::CudaMeasureCore> cuda;  // uploaded on the first CUDA run
  mutable std::unique_ptr<detail::CudaMeasurePost> post;  // the part's BVH, with it
#endif

  Impl(const Stock& s, const gcode::MoveList& m, const std::map<int, Cutter>& t, SdfFn b,
       const Mesh& p, const MeasureOptions& o)
      : stock(s), moves(m), blank(std::move(b)), part(p), opts(o), tools(t) {
    v = s.spec().voxel;
    w = s.spec().rampHalfWidth();
    view = s.view();
    tMax = (s.spec().dims.cast<double>() * v).norm() + v;
    rGather = 1.5 * v;
    window = 2.5 * v;
    rPrune = window + 0.1 * v;
    rClamp = 3.0 * v;
    sweepTol = 1e-4 * v;
    if (opts.gougeTolerance < 0) opts.gougeTolerance = 1e-3 * v;
    // Within the tolerance below, a residual cannot be cut short; checking only longer ones keeps
    // the mesh distance query off the scallop-sized majority.
    residualCheckFrom = 0.1 * v + 1e-6;
    partQuery = std::make_unique<MeshQuery>(part);
    if (tools.empty()) throw UsageError("measurement needs at least one tool");
    // Tool shapes exactly as Simulation builds them (same overlap), so the swept bodies match.
    const double overlap = 4 * w + v;
    std::map<int, int> shapeOf;
    for (const auto& [number, cutter] : tools) {
      shapeOf[number] = int(shapes.size());
      shapes.push_back(makeToolShape(cutter, overlap));
      cutters.push_back(cutter);
    }
    // Ten times the simulation's pose budget (chords 0.001 voxel, rotary sub-steps 0.005 voxel),
    // unless that needs more than opts.maxPrimitives primitives (long 4-axis programs: the sub-step
    // count grows with the budget): then 3×, then the simulation's own (0.05 voxel), and
    // uncertainty() grows with it.
    PrimitiveContext ctx;
    ctx.axis = programRotaryAxis(m) == RotaryAxis::B ? 1 : 0;
    ctx.materialRadius = s.materialRadius(ctx.axis);
    const double rs = ctx.materialRadius + rClamp;
    shapeOfMove.assign(m.size(), -1);
    chunkStart.assign(m.size() + 1, 0);
    groupStart.assign(m.size() + 1, 0);
    auto dispOf = [&](const CutPrimitive& r, uint32_t first, uint32_t count) {
      double disp = 0;
      for (uint32_t k = 0; k < count; ++k) {
        const CutPrimitive& q = prims[first + k];
        double d0 = 0, d1 = 0;
        for (int a = 0; a < 3; ++a) {
          d0 += (q.p0[a] - r.p0[a]) * (q.p0[a] - r.p0[a]);
          d1 += (q.p1[a] - r.p1[a]) * (q.p1[a] - r.p1[a]);
        }
        // Translation of corresponding poses plus the rotation of any body point within rs of
        // the rotary axis (only those can be near the material).
        disp = std::max(disp, std::sqrt(std::max(d0, d1)) + std::abs(q.a - r.a) * rs);
      }
      return disp * (1 + 1e-9) + 1e-9;
    };
    auto build = [&](double factor) {
      prims.clear();
      chunks.clear();
      groups.clear();
      threeAxis = true;
      ctx.voxel = factor * v;
      for (size_t i = 0; i < m.size(); ++i) {
        const gcode::Move& mv = m[i];
        chunkStart[i] = uint32_t(chunks.size());
        groupStart[i] = uint32_t(groups.size());
        if (std::abs(mv.to[3]) > 1e-12 || std::abs(mv.from[3]) > 1e-12 ||
            std::abs(mv.toBC[0]) > 1e-12 || std::abs(mv.fromBC[0]) > 1e-12)
          threeAxis = false;
        // Simulation's rules: nothing cut on the way from the unknown start, nor before the first
        // tool change with several tools; one tool serves every number.
        if (mv.fromUnknown) continue;
        int sh = -1;
        if (shapes.size() == 1) {
          sh = 0;
        } else {
          const auto it = shapeOf.find(mv.tool);
          if (it == shapeOf.end()) continue;
          sh = it->second;
        }
        shapeOfMove[i] = sh;
        const size_t first = prims.size();
        appendPrimitives(mv, uint32_t(i), uint32_t(sh), shapes[size_t(sh)], ctx, prims);
        if (factor < 1 && prims.size() > opts.maxPrimitives) return false;
        for (size_t c = first; c < prims.size(); c += kChunk) {
          Chunk ch{};
          ch.first = uint32_t(c);
          ch.count = uint32_t(std::min<size_t>(kChunk, prims.size() - c));
          ch.rep = uint32_t(c + ch.count / 2);
          ch.disp = dispOf(prims[ch.rep], ch.first, ch.count);
          chunks.push_back(ch);
        }
        const size_t nch = chunks.size() - chunkStart[i];
        for (size_t g = 0; g < nch; g += kChunk) {
          Chunk gr{};
          gr.first = uint32_t(chunkStart[i] + g);
          gr.count = uint32_t(std::min<size_t>(kChunk, nch - g));
          const Chunk& c0 = chunks[gr.first];
          const Chunk& c1 = chunks[gr.first + gr.count - 1];
          gr.rep = uint32_t((c0.first + c1.first + c1.count) / 2);
          gr.disp = dispOf(prims[gr.rep], c0.first, c1.first + c1.count - c0.first);
          groups.push_back(gr);
        }
      }
      chunkStart[m.size()] = uint32_t(chunks.size());
      groupStart[m.size()] = uint32_t(groups.size());
      return true;
    };
    for (const double f : {0.1, 0.3, 1.0})
      if (build(f)) {
        poseFactor = f;
        break;
      }
    lastMoveOfShape.assign(shapes.size(), -1);
    for (size_t i = 0; i < m.size(); ++i)
      if (shapeOfMove[i] >= 0) lastMoveOfShape[size_t(shapeOfMove[i])] = int64_t(i);
    prims.shrink_to_fit();
    if (const BlankShapeFn* bs = blank.target<BlankShapeFn>()) blankShape = bs->s;
    mview.prims = prims.data();
    mview.shapes = shapes.data();
    mview.chunks = chunks.data();
    mview.chunkStart = chunkStart.data();
    mview.groups = groups.data();
    mview.groupStart = groupStart.data();
    mview.shapeOfMove = shapeOfMove.data();
    mview.nMoves = uint32_t(m.size());
    mview.table = stock.table().data();
    mview.movePool = stock.movePool().data();
    const Vec3i bd = stock.brickDims();
    mview.bdx = bd.x();
    mview.bdy = bd.y();
    mview.bdz = bd.z();
    mview.grid = view;
    mview.v = v;
    mview.w = w;
    mview.tMax = tMax;
    mview.rGather = rGather;
    mview.rPrune = rPrune;
    mview.rClamp = rClamp;
    mview.window = window;
    mview.sweepTol = sweepTol;
  }

  // The error bound (measure.h): attribution quantisation (one byte of the ramp, w/128), the pose
  // budget of the regenerated primitives (rotary sub-steps 0.05·factor voxel; chords less), the
  // swept-distance search (1e-4 voxel).
  double uncertainty() const {
    return v * (stock.spec().rampVoxels / 256.0 + 0.05 * poseFactor + 1e-4);
  }

  // The shared per-sample math (measure_impl.h) on this measurer's data, with the blank either
  // analytic (the same functor the kernel runs) or the host SdfFn (mesh blanks).
  template <class F>
  decltype(auto) withEval(F&& f) const {
    if (blankShape.kind != detail::kBlankOther) {
      const detail::MeasureEval<detail::BlankShape> e{mview, blankShape};
      return f(e);
    }
    const HostBlank hb{&blank};
    const detail::MeasureEval<HostBlank> e{mview, hb};
    return f(e);
  }

  static PointDeviation toPoint(const detail::MeasureResult& r) {
    PointDeviation d;
    d.deviation = r.deviation;
    d.move = r.move;
    d.touched = r.touched != 0;
    d.exact = r.exact != 0;
    return d;
  }

  PointDeviation deviation(const Vec3d& p, const Vec3d& n, Scratch& s) const {
    PointDeviation d = alongNormal(p, n, s);
    correctGouge(p, n, d);
    correctResidual(p, n, d, s);
    return d;
  }

  // A residual is the stock above this surface point, not above another. Along the normal, but
  // (1) no farther than where the ray leaves the point's own Voronoi cell of the part, i.e. where
  // another part of the surface becomes nearer than p, and (2) never less than the distance from
  // p to the nearest air (taken as the shortest exit over a fan of rays tilted 30° to 70° from the
  // normal in 10° steps, 12 azimuths each; an upper bound on that distance):
  //     residual = min(T, max(tCell, dAir)).
  // Why: a wall sample next to a band of stock left along the adjacent wall has its normal running
  // inside that band all the way across (pocket read 40 mm); (1) cuts it to the distance to the
  // adjacent wall and (2) keeps it no thinner than the stock actually around p (in a corner
  // tighter than the ball the corner point reads the classic R(√2 − 1), not 0). Chosen over a
  // plain fan because over a flat or convex surface the nearest part point of p + t·n is p itself
  // for any t, so tCell = T and every reading there stays exactly as it was: floors, allowances
  // and scallops, the tall ones on steep convex flanks included; the bound only acts inside
  // concave corners. g(t) = t − dPart(p + t·n) is nondecreasing (dPart is 1-Lipschitz) and 0 at
  // t = 0, so the first t where it exceeds the tolerance (facets of a tessellated concave surface)
  // is found by bisection.
  // The Voronoi-cell tolerance of correctResidual (mm): facets of a tessellated concave surface.
  double residualTol() const { return 1e-6 + 0.1 * v; }
  // The device pre-filter flags a sample when a part triangle lies within T − tol + this margin
  // (mm) of p + T·n: far above the rounding of either distance computation, far below tol.
  static constexpr double kResidualFilterMargin = 1e-7;

  void correctResidual(const Vec3d& p, const Vec3d& n, PointDeviation& d, Scratch& s) const {
    const double T = d.deviation;
    if (!(T > residualCheckFrom)) return;
    const double tol = residualTol();
    auto g = [&](double t) { return t - partQuery->unsignedDistance(p + t * n); };
    if (g(T) <= tol) return;
    double a = 0, b = T;
    for (int it = 0; it < 60 && b - a > 1e-9; ++it) {
      const double mid = 0.5 * (a + b);
      if (g(mid) > tol)
        b = mid;
      else
        a = mid;
    }
    const double tCell = std::max(a, 0.0);
    // The fan (only here, in concave corners: 60 rays).
    const Vec3d e1 =
        (std::abs(n.x()) < 0.9 ? Vec3d::UnitX() : Vec3d::UnitY()).cross(n).normalized();
    const Vec3d e2 = n.cross(e1);
    double dAir = T;
    for (const double tilt : {30.0, 40.0, 50.0, 60.0, 70.0}) {
      const double ct = std::cos(tilt * kPi / 180), st = std::sin(tilt * kPi / 180);
      for (int k = 0; k < 12; ++k) {
        const double az = k * kPi / 6;
        const Vec3d dir = ct * n + st * (std::cos(az) * e1 + std::sin(az) * e2);
        const PointDeviation r = alongNormal(p, dir, s);
        if (r.deviation > 0) dAir = std::min(dAir, r.deviation);
      }
    }
    d.deviation = std::min(T, std::max(tCell, dAir));
  }

  void correctGouge(const Vec3d& p, const Vec3d& n, PointDeviation& d) const {
    if (!(d.deviation < -opts.gougeTolerance)) return;
    // Only removed points inside the part count: stop where the ray leaves it.
    const double tExit = partQuery->rayHit(p - 1e-6 * n, -n) + 1e-6;
    const double L = std::min(-d.deviation, tExit);
    // The cut runs through the part along this ray: the depth no longer depends on where (or
    // whether) the crossing was found beyond it.
    if (-d.deviation >= tExit) d.exact = true;
    const double dEnd = partQuery->unsignedDistance(p - L * n);
    if (dEnd >= L * (1 - 1e-9) - 1e-9) {  // the usual case: the ray stays deepest at its end
      d.deviation = -L;
      return;
    }
    const int steps = 64;
    double best = dEnd, bestT = L;
    for (int i = 1; i < steps; ++i) {
      const double t = L * i / steps, dd = partQuery->unsignedDistance(p - t * n);
      if (dd > best) {
        best = dd;
        bestT = t;
      }
    }
    // Golden section around the best sample (the distance along the ray is 1-Lipschitz).
    double a = std::max(0.0, bestT - L / steps), b = std::min(L, bestT + L / steps);
    const double g = 0.6180339887498949;
    for (int it = 0; it < 40 && b - a > 1e-9; ++it) {
      const double c = b - g * (b - a), e = a + g * (b - a);
      const double fc = partQuery->unsignedDistance(p - c * n),
                   fe = partQuery->unsignedDistance(p - e * n);
      best = std::max(best, std::max(fc, fe));
      if (fc > fe)
        b = e;
      else
        a = c;
    }
    d.deviation = -std::min(L, best);
  }

  // The crossing near p first, the way exactDeviation defines it: the exact stock SDF at p (moves

  // The crossing near p first, the way exactDeviation defines it: the exact stock SDF at p (moves
  // attributed to the voxels around p) says material or air, then the first exit outwards /
  // first material inwards within the window. Only when there is none near p does the voxel
  // bracket say where to look. Why not the voxel bracket first: at a sharp convex edge of the
  // part whose side wall is the blank's wall, the trilinear field rounds the edge (it reads air
  // at the top face's edge samples) and the bracket started on the wrong crossing, deep below,
  // where no move cut; the gouge then read the distance to the side wall (~0.045 mm false gouges
  // along the edges of freeform_mold, no source line). measure_impl.h: MeasureEval::alongNormal.
  PointDeviation alongNormal(const Vec3d& p, const Vec3d& n, Scratch& s) const {
    s.overflow = false;
    return withEval([&](const auto& e) {
      return toPoint(
          e.alongNormal(detail::V3{p.x(), p.y(), p.z()}, detail::V3{n.x(), n.y(), n.z()}, s));
    });
  }

  PointDeviation exactDeviation(const Vec3d& p, const Vec3d& n, double range) const {
    PointDeviation d = exactAlongNormal(p, n, range);
    correctGouge(p, n, d);
    return d;
  }

  PointDeviation exactAlongNormal(const Vec3d& p, const Vec3d& n, double range) const {
    // All primitives whose swept body comes within range of p.
    Scratch ps;
    ps.moves.m.resize(moves.size());
    std::iota(ps.moves.m.begin(), ps.moves.m.end(), 0u);
    const detail::V3 P{p.x(), p.y(), p.z()}, N{n.x(), n.y(), n.z()};
    return withEval([&](const auto& e) {
      e.prune(P, ps.moves, range + v, ps.kept, ps.keptC);
      const double clamp = range + 2 * v;
      auto f = [&](double t) {
        return e.stockSdf(detail::along(P, t, N), ps.kept, ps.keptC, clamp);
      };
      detail::MeasureResult out{0, kNoMove, 0, 1};
      const double step = 0.02 * v;
      const double f0 = f(0);
      double fa = f0, t = 0;
      bool found = false;
      if (f0 <= 0) {  // material at p: the first exit outwards
        while (t < range) {
          const double t1 = std::min(range, t + step), f1 = f(t1);
          if (f1 >= 0) {
            t = e.root(f, t, t1, fa, f1);
            found = true;
            break;
          }
          t = t1;
          fa = f1;
        }
      } else {  // air at p: the first material inwards
        while (t > -range) {
          const double t1 = std::max(-range, t - step), f1 = f(t1);
          if (f1 <= 0) {
            t = e.root(f, t1, t, f1, fa);
            found = true;
            break;
          }
          t = t1;
          fa = f1;
        }
      }
      out.deviation = t;
      out.exact = found;
      e.surfaceAt(detail::along(P, t, N), ps.kept, ps.keptC, ps.ds, out);
      return toPoint(out);
    });
  }

  // stage (optional): called once with the sample count, returns where to write each sample's
  // p and n as well (6 doubles; the CUDA path's pinned staging, so no separate pass copies them).
  // weightSum (optional): the sum of the weights (the part's area), in fixed blocks.
  SampleVector sampleSurface(double* spacingOut, const std::function<double*(size_t)>& stage = {},
                             double* weightSum = nullptr) const {
    const size_t nt = part.triangles.size();
    std::vector<double> area(nt);
    parallelFor(int64_t(nt), [&](int64_t t) {
      area[size_t(t)] = 0.5 * (part.corner(size_t(t), 1) - part.corner(size_t(t), 0))
                                  .cross(part.corner(size_t(t), 2) - part.corner(size_t(t), 0))
                                  .norm();
    });
    double total = 0;
    for (size_t t = 0; t < nt; ++t) total += area[t];
    double h = opts.spacing > 0 ? opts.spacing : v;
    if (total / (h * h) > double(opts.maxSamples)) h = std::sqrt(total / double(opts.maxSamples));
    if (spacingOut) *spacingOut = h;
    // Per triangle area/h² samples, the fraction rounded by a hash (unbiased, deterministic).
    std::vector<uint64_t> start(nt + 1, 0);
    for (size_t t = 0; t < nt; ++t) {
      const double e = area[t] / (h * h);
      start[t + 1] = start[t] + uint64_t(std::floor(e + hash01(opts.seed * 1000003ull + t)));
    }
    // Unconstructed (SampleVector): every field of every sample is written below, in parallel, so
    // the pages are first touched on all threads.
    SampleVector out(start[nt]);
    double covered = 0;
    for (size_t t = 0; t < nt; ++t)
      if (start[t + 1] > start[t]) covered += area[t];
    const double scale = covered > 0 ? total / covered : 1.0;
    // In blocks of samples rather than per triangle: a part with a few large facets (a plate's
    // two top triangles hold nearly all samples) would otherwise run on a few threads. Each
    // sample is the same function of (triangle, its index k there) either way.
    const uint64_t nSamples = start[nt], block = 4096;
    double* pn = stage ? stage(size_t(nSamples)) : nullptr;
    std::vector<double> blockWeight(weightSum ? size_t((nSamples + block - 1) / block) : 0);
    parallelFor(
        int64_t((nSamples + block - 1) / block),
        [&](int64_t bi) {
          double wsum = 0;
          const uint64_t b0 = uint64_t(bi) * block, b1 = std::min(nSamples, b0 + block);
          size_t t = size_t(std::upper_bound(start.begin(), start.end(), b0) - start.begin()) - 1;
          for (uint64_t i = b0; i < b1; ++t) {
            while (start[t + 1] <= i) ++t;
            const uint64_t cnt = start[t + 1] - start[t];
            const Vec3d a = part.corner(t, 0), b = part.corner(t, 1), c = part.corner(t, 2);
            const Vec3d nrm = (b - a).cross(c - a).normalized();
            // R2 low-discrepancy points with a per-triangle offset, folded area-uniformly onto the
            // triangle (stratified: no clumps, no holes at the sample scale).
            const double o1 = hash01(opts.seed * 7919ull + 2 * t),
                         o2 = hash01(opts.seed * 7919ull + 2 * t + 1);
            const double wt = area[t] / double(cnt) * scale;
            for (const uint64_t end = std::min(b1, start[t + 1]); i < end; ++i) {
              const uint64_t k = i - start[t];
              const double u = frac(o1 + double(k) * 0.7548776662466927);
              const double vv = frac(o2 + double(k) * 0.5698402909980532);
              const double su = std::sqrt(u);
              SurfaceSample* s = ::new (static_cast<void*>(&out[i])) SurfaceSample;
              s->p = (1 - su) * a + su * (1 - vv) * b + su * vv * c;
              s->n = nrm;
              s->tri = uint32_t(t);
              s->weight = wt;
              wsum += wt;
              if (pn) {
                double* o = pn + 6 * i;
                for (int ax = 0; ax < 3; ++ax) {
                  o[ax] = s->p[ax];
                  o[3 + ax] = s->n[ax];
                }
              }
            }
          }
          if (weightSum) blockWeight[size_t(bi)] = wsum;
        },
        2);
    if (weightSum) {
      *weightSum = 0;
      for (const double w : blockWeight) *weightSum += w;
    }
    return out;
  }

  bool inTriangle(uint32_t t, const Vec3d& q) const {
    const Vec3d a = part.corner(t, 0), b = part.corner(t, 1), c = part.corner(t, 2);
    const Vec3d n = (b - a).cross(c - a);
    const double n2 = n.squaredNorm();
    const double l1 = (c - b).cross(q - b).dot(n) / n2, l2 = (a - c).cross(q - c).dot(n) / n2;
    const double l3 = 1 - l1 - l2;
    const double eps = -1e-9;
    return l1 >= eps && l2 >= eps && l3 >= eps;
  }

  // Pattern searches in the samples' tangent planes for the local maxima of sign·deviation, one
  // per job (sample, sign); steps that leave a sample's triangle are projected on the mesh and
  // kept only where it is coplanar. Returns each search's (position, deviation).
  //
  // The searches advance in lockstep: each round takes every active search's 8 trial points and
  // evaluates all of them in one parallel loop, then moves each search as it would alone (the
  // first strictly better trial, else halve the step). The result is that of running each search
  // by itself; the time is the total work over all threads — with 33 searches of ~100
  // evaluations on 16 threads, one task per search left a third wave for one search.
  std::vector<std::pair<Vec3d, double>> refineAll(
      const std::vector<std::pair<const SurfaceSample*, double>>& jobs, double h,
      size_t& evals) const {
    struct Search {
      const SurfaceSample* s;
      double sign;
      Vec3d e1, e2, pos;
      double best, step;
      int budget = 400;
    };
    const double minStep = 1e-4 * v;
    std::vector<Search> st;
    st.reserve(jobs.size());
    for (const auto& [smp, sign] : jobs) {
      Search x;
      x.s = smp;
      x.sign = sign;
      x.e1 = (part.corner(smp->tri, 1) - part.corner(smp->tri, 0)).normalized();
      x.e2 = smp->n.cross(x.e1).normalized();
      x.pos = smp->p;
      x.best = sign * smp->deviation;
      x.step = 0.5 * h;
      st.push_back(x);
    }
    struct Trial {
      size_t search;
      Vec3d q;
      double val;
      bool valid;
    };
    std::vector<Trial> trials;
    for (;;) {
      trials.clear();
      for (size_t j = 0; j < st.size(); ++j) {
        const Search& x = st[j];
        if (!(x.step > minStep && x.budget > 0)) continue;
        for (int k = 0; k < 8; ++k) {
          const double ang = k * kPi / 4;
          trials.push_back(
              {j, x.pos + x.step * (std::cos(ang) * x.e1 + std::sin(ang) * x.e2), 0, false});
        }
      }
      if (trials.empty()) break;
      const int64_t nTrials = int64_t(trials.size());
#pragma omp parallel for schedule(dynamic, 1)
      for (int64_t ti = 0; ti < nTrials; ++ti) {
        [&] {
          Trial& tr = trials[size_t(ti)];
          const SurfaceSample& s = *st[tr.search].s;
          // A peak between samples lies within a spacing of one; staying there also keeps
          // the search out of neighbouring regions (e.g. uncut material next to a scallop).
          if ((tr.q - s.p).norm() > h) return;
          if (!inTriangle(s.tri, tr.q)) {
            const Vec3d pr = partQuery->closestPoint(tr.q);
            if (std::abs((pr - s.p).dot(s.n)) > 1e-7 || (pr - tr.q).norm() > 1e-7) return;
            tr.q = pr;
          }
          tr.val = st[tr.search].sign * deviation(tr.q, s.n, scratch()).deviation;
          tr.valid = true;
        }();
      }
      for (size_t t0 = 0; t0 < trials.size(); t0 += 8) {
        Search& x = st[trials[t0].search];
        Vec3d bestQ = x.pos;
        double bestV = x.best;
        for (size_t t = t0; t < t0 + 8; ++t) {
          if (!trials[t].valid) continue;
          ++evals;
          --x.budget;
          if (trials[t].val > bestV) {
            bestV = trials[t].val;
            bestQ = trials[t].q;
          }
        }
        if (bestV > x.best) {
          x.best = bestV;
          x.pos = bestQ;
        } else {
          x.step *= 0.5;
        }
      }
    }
    std::vector<std::pair<Vec3d, double>> out;
    out.reserve(st.size());
    for (const Search& x : st) out.emplace_back(x.pos, x.sign * x.best);
    return out;
  }

  // Can the tool of move `mv` touch the part at p with normal n without cutting into it elsewhere?
  // A ball (or a bull's corner) tangent at p has its centre at p + R·n; it fits iff that centre is
  // at least R from the part. 3-axis only; flat ends are taken as always reaching.
  //
  // Which tool: the surface may have been formed by a roughing tool that stopped at its allowance
  // (hemisphere_plate: the flat's 0.3 mm layer in the corner around the sphere's base, which the
  // finishing ball cannot enter). Whether THAT tool could reach says nothing about finishing, so
  // where other tools cut after move `mv`, the point counts as reachable iff one of them reaches
  // it; only the last tool used there is judged by itself.
  bool accessible(const Vec3d& p, const Vec3d& n, uint32_t mv) const {
    if (!threeAxis || mv == kNoMove || shapeOfMove[mv] < 0) return true;
    const int own = shapeOfMove[mv];
    bool anyLater = false;
    for (size_t sh = 0; sh < shapes.size(); ++sh) {
      if (int(sh) == own || lastMoveOfShape[sh] <= int64_t(mv)) continue;
      anyLater = true;
      if (reaches(cutters[sh], p, n)) return true;
    }
    return anyLater ? false : reaches(cutters[size_t(own)], p, n);
  }

  // Can `c` (3-axis) touch the part at p with normal n without cutting it elsewhere? The corner
  // torus (a ball's sphere) tangent at p has its tube centre at p + R2·n: it fits iff that centre
  // is at least R2 from the part. A flat end (and a bull's flat radius R1 + R2) against a steep
  // wall: its side tangent at p has the axis at p + Rt·n_xy; the body at one radius above p must
  // be Rt clear of the part (one radius up so the floor under a wall sample does not count: the
  // end face sits on it). Flat ends on shallow surfaces reach (a disk edge reaches into any corner
  // of a floor).
  bool reaches(const Cutter& c, const Vec3d& p, const Vec3d& n) const {
    const double R2 = c.params().R2, Rt = c.params().R1 + R2;
    if (R2 > 0) {
      const Vec3d centre = p + R2 * n;
      if (partQuery->signedDistance(centre) < R2 - (0.05 * v + 1e-4 * R2)) return false;
    }
    const Vec3d nh(n.x(), n.y(), 0);
    if (Rt > 0 && std::abs(n.z()) < 0.5 && nh.norm() > 1e-9 && c.params().R1 > 0) {
      const Vec3d axis = p + Rt * nh.normalized() + Vec3d(0, 0, Rt);
      if (partQuery->signedDistance(axis) < Rt - (0.05 * v + 1e-4 * Rt)) return false;
    }
    return true;
  }

  // The per-sample pass on the device (alongNormal of every sample), then the mesh corrections
  // on the host; samples the device could not hold are measured whole on the host. The samples
  // go to the device through pinned staging, written by the sampler as it makes them; the
  // device then flags the few samples whose residual check could change them
  // (measure_post_cuda.h: a part triangle within T − tol + margin of p + T·n), so the host asks
  // CGAL only for those and for the gouging ones (correctGouge), and otherwise just stores the
  // device's reading.
  //
  // The store pass runs in the statistics' blocks (kStatBlk) and calls onBlock(block, first, end)
  // on each block right after storing it, while its samples are still in cache.
  //
  // The caller holds cudaMutex from the staging (sampleSurface's stage: stageOnDevice) to the end
  // of this call (the pinned buffers are reused); the samples are staged already.
  // The device's data is uploaded on the first call (ensureCuda).
  void ensureCuda() const {
#if defined(VOXCAM_HAVE_CUDA)
    try {
      if (!cuda) {
        detail::MeasureDeviceData d;
        d.view = mview;
        d.blank = blankShape;
        d.nPrims = prims.size();
        d.nShapes = shapes.size();
        d.nChunks = chunks.size();
        d.nGroups = groups.size();
        d.nTable = stock.table().size();
        d.nMovePool = stock.movePool().size();
        d.nBytePool = stock.pool().size();
        cuda = std::make_unique<detail::CudaMeasureCore>(d);
        std::vector<double> verts(9 * part.triangles.size());
        for (size_t k = 0; k < part.triangles.size(); ++k)
          for (int c = 0; c < 3; ++c) {
            const Vec3d q = part.corner(k, c);
            for (int a = 0; a < 3; ++a) verts[9 * k + 3 * size_t(c) + size_t(a)] = q[a];
          }
        post = std::make_unique<detail::CudaMeasurePost>(detail::buildPartBvh(verts));
      }
    } catch (const std::runtime_error& e) {
      throw ResourceError(e.what(), "measure --backend cuda");
    }
#else
    throw UsageError("this voxcam was built without CUDA", "measure --backend cuda");
#endif
  }

  double* stageOnDevice(size_t count) const {
#if defined(VOXCAM_HAVE_CUDA)
    ensureCuda();
    try {
      return cuda->stage(count);
    } catch (const std::runtime_error& e) {
      throw ResourceError(e.what(), "measure --backend cuda");
    }
#else
    (void)count;
    throw UsageError("this voxcam was built without CUDA", "measure --backend cuda");
#endif
  }

  void evaluateOnDevice(Measurement& m,
                        const std::function<void(size_t, size_t, size_t)>& onBlock) const {
#if defined(VOXCAM_HAVE_CUDA)
    using Clock = std::chrono::steady_clock;
    SampleVector& S = m.samples;
    const auto t0 = Clock::now();
    detail::MeasureDeviceTiming t;
    std::vector<uint32_t> hostIdx, flagged;
    double postS = 0;
    const detail::MeasureResult* res = nullptr;
    ensureCuda();
    try {
      res = cuda->evaluateStaged(S.size(), hostIdx, &t);
      post->residualFlags(cuda->deviceSamples(), cuda->deviceResults(), S.size(), residualCheckFrom,
                          residualTol(), kResidualFilterMargin, flagged, &postS);
    } catch (const std::runtime_error& e) {
      throw ResourceError(e.what(), "measure --backend cuda");
    }
    m.kernelSeconds = t.kernelS + postS;
    m.transferSeconds = t.uploadS + t.downloadS;
    m.deviceTier2Samples = t.tier2;
    m.hostFallbackSamples = t.host;
    const auto t1 = Clock::now();
    m.phases.device = std::chrono::duration<double>(t1 - t0).count();
    // 1: measured whole on the host; 2: the residual check asks CGAL.
    std::vector<uint8_t> todo(S.size(), 0);
    for (const uint32_t i : flagged) todo[i] = 2;
    for (const uint32_t i : hostIdx) todo[i] = 1;
    m.hostCorrected = flagged.size();
    forBlocks(S.size(), [&](size_t bi, size_t i0, size_t i1) {
      for (size_t i = i0; i < i1; ++i) {
        SurfaceSample& s = S[i];
        PointDeviation d;
        if (todo[i] == 1) {
          d = deviation(s.p, s.n, scratch());
        } else {
          d = toPoint(res[i]);
          correctGouge(s.p, s.n, d);  // returns at once unless the sample gouges
          if (todo[i] == 2) correctResidual(s.p, s.n, d, scratch());
        }
        s.deviation = d.deviation;
        s.move = d.move;
        s.flags = uint8_t((d.touched ? kSampleTouched : 0) | (d.exact ? 0 : kSampleInexact));
      }
      onBlock(bi, i0, i1);
    });
    m.phases.correct = std::chrono::duration<double>(Clock::now() - t1).count();
#else
    (void)m;
    (void)onBlock;
    throw UsageError("this voxcam was built without CUDA", "measure --backend cuda");
#endif
  }

  Measurement run() const;
};

namespace {

// The per-sample columns the statistics passes read (deviation, weight, flags: 17 bytes a
// sample instead of the sample's 80), copied once after the evaluation: each pass over 1M
// samples then streams 17 MB, not 80.
struct Columns {
  std::vector<double, NoInitAllocator<double>> dev, wt;
  std::vector<uint8_t, NoInitAllocator<uint8_t>> flags;
};

// Area-weighted max, mean and p95 (weightedSelect at 95 % of the weight) of r = max(0, deviation)
// over the samples where keep(i).
template <typename Keep>
DeviationStats weightedStats(const Columns& c, Keep&& keep) {
  DeviationStats st;
  const size_t n = c.dev.size();
  const size_t nb = (n + kStatBlk - 1) / kStatBlk;
  struct Part {
    double sw = 0, sv = 0, mx = -kBig, mn = kBig;
  };
  std::vector<Part> ps(nb);
  // Sums in locals, stored once per block (blocks' parts share cache lines).
  forBlocks(n, [&](size_t bi, size_t i0, size_t i1) {
    Part P;
    for (size_t i = i0; i < i1; ++i) {
      if (!keep(i)) continue;
      const double r = std::max(0.0, c.dev[i]);
      P.sw += c.wt[i];
      P.sv += c.wt[i] * r;
      P.mx = std::max(P.mx, r);
      P.mn = std::min(P.mn, r);
    }
    ps[bi] = P;
  });
  double sw = 0, sv = 0, mx = -kBig, mn = kBig;
  for (const Part& P : ps) {
    sw += P.sw;
    sv += P.sv;
    mx = std::max(mx, P.mx);
    mn = std::min(mn, P.mn);
  }
  if (!(mx >= mn)) return st;  // no sample kept
  st.max = mx;
  st.mean = sw > 0 ? sv / sw : 0;
  st.p95 = weightedSelect(
      n, keep, [&](size_t i) { return std::max(0.0, c.dev[i]); }, [&](size_t i) { return c.wt[i]; },
      mn, mx, 0.95 * sw, mx);
  return st;
}

// Connected components of the samples idx (links up to `link` mm) through a sorted cell grid;
// comp[k] is the component of idx[k]. Returns the component count.
int components(const SampleVector& S, const std::vector<size_t>& idx, double link,
               std::vector<int>& comp) {
  const double cell = link;
  auto key = [&](const Vec3i& c) {
    return (uint64_t(uint32_t(c.x()) & 0x1fffff) << 42) |
           (uint64_t(uint32_t(c.y()) & 0x1fffff) << 21) | uint64_t(uint32_t(c.z()) & 0x1fffff);
  };
  auto cellOf = [&](const Vec3d& p) -> Vec3i { return (p / cell).array().floor().cast<int>(); };
  std::vector<std::pair<uint64_t, uint32_t>> grid(idx.size());
  for (size_t k = 0; k < idx.size(); ++k) grid[k] = {key(cellOf(S[idx[k]].p)), uint32_t(k)};
  std::sort(grid.begin(), grid.end());
  comp.assign(idx.size(), -1);
  int nc = 0;
  std::vector<size_t> stack;
  for (size_t k0 = 0; k0 < idx.size(); ++k0) {
    if (comp[k0] >= 0) continue;
    comp[k0] = nc;
    stack.assign(1, k0);
    while (!stack.empty()) {
      const size_t k = stack.back();
      stack.pop_back();
      const Vec3d& p = S[idx[k]].p;
      const Vec3i c = cellOf(p);
      for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const uint64_t kk = key(c + Vec3i(dx, dy, dz));
            auto it = std::lower_bound(grid.begin(), grid.end(), std::make_pair(kk, uint32_t(0)));
            for (; it != grid.end() && it->first == kk; ++it) {
              const size_t o = it->second;
              if (comp[o] >= 0) continue;
              if ((S[idx[o]].p - p).norm() > link) continue;
              comp[o] = nc;
              stack.push_back(o);
            }
          }
    }
    ++nc;
  }
  return nc;
}

// Samples in a sorted cell grid for neighbourhood queries.
struct SampleGrid {
  double cell;
  std::vector<std::pair<uint64_t, uint32_t>> keys;
  static uint64_t key(const Vec3i& c) {
    return (uint64_t(uint32_t(c.x()) & 0x1fffff) << 42) |
           (uint64_t(uint32_t(c.y()) & 0x1fffff) << 21) | uint64_t(uint32_t(c.z()) & 0x1fffff);
  }
  Vec3i cellOf(const Vec3d& p) const { return (p / cell).array().floor().cast<int>(); }
  SampleGrid(const SampleVector& S, double c) : cell(c), keys(S.size()) {
    for (size_t i = 0; i < S.size(); ++i) keys[i] = {key(cellOf(S[i].p)), uint32_t(i)};
    std::sort(keys.begin(), keys.end());
  }
  // f(sample index) for the samples in the 27 cells around p; stops when f returns true.
  template <typename F>
  bool any(const Vec3d& p, F&& f) const {
    const Vec3i c = cellOf(p);
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const uint64_t kk = key(c + Vec3i(dx, dy, dz));
          auto it = std::lower_bound(keys.begin(), keys.end(), std::make_pair(kk, uint32_t(0)));
          for (; it != keys.end() && it->first == kk; ++it)
            if (f(size_t(it->second))) return true;
        }
    return false;
  }
};

// f(i) for i in [0, n), one index per OpenMP task: for a few long tasks (the pattern searches),
// where parallelFor's chunks of 64 would put them all on one thread.
template <typename F>
void parallelEach(int64_t n, F&& f) {
#pragma omp parallel for schedule(dynamic, 1)
  for (int64_t i = 0; i < n; ++i) f(i);
}

// Greedy non-maximum suppression: up to k sample indices of the largest deviation, each farther
// than `sep` from those chosen before. v: (−deviation, index) of the candidates (reordered).
std::vector<size_t> pickSeeds(const SampleVector& s, std::vector<std::pair<double, size_t>>& v,
                              int k, double sep) {
  const size_t top = std::min<size_t>(v.size(), 20000);
  // The top `top` in order (as partial_sort would give them, in O(n + top log top)). Large lists
  // first shrink to the union of their blocks' tops, on all threads: the pairs are distinct (the
  // index), so the global top is the top of that union, in the same order.
  const size_t blk = 8 * top;
  if (v.size() > 4 * blk) {
    const size_t nb = (v.size() + blk - 1) / blk;
    parallelEach(int64_t(nb), [&](int64_t b) {
      const auto first = v.begin() + std::ptrdiff_t(size_t(b) * blk);
      const auto last = v.begin() + std::ptrdiff_t(std::min(v.size(), size_t(b + 1) * blk));
      if (last - first > std::ptrdiff_t(top))
        std::nth_element(first, first + std::ptrdiff_t(top), last);
    });
    size_t w = 0;
    for (size_t b = 0; b < nb; ++b) {
      const size_t f = b * blk, l = std::min(v.size(), f + blk);
      for (size_t i = f; i < std::min(l, f + top); ++i) v[w++] = v[i];
    }
    v.resize(w);
  }
  if (top < v.size()) std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(top), v.end());
  std::sort(v.begin(), v.begin() + std::ptrdiff_t(top));
  std::vector<size_t> out;
  for (size_t i = 0; i < top && int(out.size()) < k; ++i) {
    bool far = true;
    for (const size_t o : out)
      if ((s[o].p - s[v[i].second].p).squaredNorm() < sep * sep) {
        far = false;
        break;
      }
    if (far) out.push_back(v[i].second);
  }
  return out;
}

}  // namespace

Measurement Measurer::Impl::run() const {
  using Clock = std::chrono::steady_clock;
  auto since = [](Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
  };
  Measurement m;
  m.uncertainty = uncertainty();
  Backend be = resolveBackend(opts.backend);
  if (be == Backend::Cuda && blankShape.kind == detail::kBlankOther) be = Backend::Cpu;
  m.backend = be;
  // On CUDA the sampler writes the samples into the device's pinned staging as it makes them;
  // the device's buffers are then ours until the evaluation is done.
  std::unique_lock<std::mutex> cudaLock;
#if defined(VOXCAM_HAVE_CUDA)
  if (be == Backend::Cuda) cudaLock = std::unique_lock<std::mutex>(cudaMutex);
#endif
  auto tPhase = Clock::now();
  double unlistedGougeMax = 0;  // the deepest region too shallow to list (it still counts)
  m.samples = sampleSurface(
      &m.spacing,
      be == Backend::Cuda ? std::function<double*(size_t)>([&](size_t n) { return stageOnDevice(n); })
                          : std::function<double*(size_t)>(),
      &m.partArea);
  SampleVector& S = m.samples;
  const double h = m.spacing;
  m.phases.sample = since(tPhase);

  // Deviation of every sample.
  const auto tEval = Clock::now();
  std::unique_ptr<Progress> prog;
  if (opts.progress && S.size() > 200000) prog = std::make_unique<Progress>("measure", S.size());
  std::atomic<bool> cancelled{false};
  auto store = [](SurfaceSample& s, const PointDeviation& d) {
    s.deviation = d.deviation;
    s.move = d.move;
    s.flags = uint8_t((d.touched ? kSampleTouched : 0) | (d.exact ? 0 : kSampleInexact));
  };
  const size_t nS = S.size();
  const size_t nBlk = (nS + kStatBlk - 1) / kStatBlk;
  struct BlockA {
    std::vector<size_t> above, gouging;
    double lo = kBig, hi = -kBig, rawMax = 0, volume = 0;
    size_t rawAt = 0;
  };
  std::vector<BlockA> blkA(nBlk);
  Columns col;
  col.dev.resize(nS);
  col.wt.resize(nS);
  col.flags.resize(nS);
  // Pass 1 of the statistics below, per block of evaluated samples (on CUDA run by the store pass
  // as each block is stored): the columns, the uncut and gouge candidates, the histogram's range,
  // the residual peak and volume.
  auto pass1 = [&](size_t bi, size_t i0, size_t i1) {
    BlockA B;  // a local, moved in once: the blocks' entries share cache lines
    for (size_t i = i0; i < i1; ++i) {
      const double d = S[i].deviation;
      col.dev[i] = d;
      col.wt[i] = S[i].weight;
      col.flags[i] = S[i].flags;
      if (d > opts.scallopLimit) B.above.push_back(i);
      if (d < -opts.gougeTolerance) B.gouging.push_back(i);
      B.lo = std::min(B.lo, d);
      B.hi = std::max(B.hi, d);
      if (d > B.rawMax) {
        B.rawMax = d;
        B.rawAt = i;
      }
      B.volume += std::max(0.0, d) * S[i].weight;
    }
    blkA[bi] = std::move(B);
  };
  if (be == Backend::Cuda) {
    evaluateOnDevice(m, pass1);
    if (cudaLock.owns_lock()) cudaLock.unlock();
  } else {
    parallelFor(
        int64_t(S.size()),
        [&](int64_t i) {
          if (cancelled.load(std::memory_order_relaxed)) return;
          if (prog && (i & 1023) == 0 && !prog->step(1024)) cancelled = true;
          SurfaceSample& s = S[size_t(i)];
          store(s, deviation(s.p, s.n, scratch()));
        },
        256);
  }
  if (prog) {
    prog->check();
    prog->finish();
  }
  m.evaluateSeconds = since(tEval);
  tPhase = Clock::now();

  // Uncut: residual beyond the scallop limit that no pass reached. Samples above the limit form
  // connected regions; a region that holds any sample whose surface is still the blank's (no tool
  // formed it) was not reached, all of it (e.g. the floor beyond the last pass, up the side of
  // that pass's tube). In the other regions (bounded by finished surface, like the strips along
  // scallop ridges) a sample is uncut where the tool could not touch it (accessible(): inner
  // corners tighter than the ball). The rest is scallop.
  // Two passes over the samples, in fixed blocks on all threads, gather the lists, sums and
  // counts below. Lists are joined in block order (so in sample order), maxima keep the first
  // sample that reaches them, sums are per block joined in block order: the figures do not
  // depend on the thread count.
  // Pass 1 (pass1 above; on CUDA the store pass ran it).
  if (be != Backend::Cuda) forBlocks(nS, pass1);
  std::vector<size_t> above, gouging;
  double histLo = kBig, histHi = -kBig, rawMax = 0;
  for (const BlockA& B : blkA) {
    above.insert(above.end(), B.above.begin(), B.above.end());
    gouging.insert(gouging.end(), B.gouging.begin(), B.gouging.end());
    histLo = std::min(histLo, B.lo);
    histHi = std::max(histHi, B.hi);
    m.residualVolume += B.volume;
    if (B.rawMax > rawMax) {
      rawMax = B.rawMax;
      m.residualPeakAt = S[B.rawAt].p;
    }
  }
  {
    std::vector<int> comp;
    const int nc = components(S, above, 2.0 * h, comp);
    std::vector<uint8_t> unreached(size_t(nc), 0);
    for (size_t k = 0; k < above.size(); ++k)
      if (!(S[above[k]].flags & kSampleTouched)) unreached[size_t(comp[k])] = 1;
    parallelFor(
        int64_t(above.size()),
        [&](int64_t k) {
          SurfaceSample& s = S[above[size_t(k)]];
          if (unreached[size_t(comp[size_t(k)])] || !accessible(s.p, s.n, s.move)) {
            s.flags |= kSampleUncut;
            col.flags[above[size_t(k)]] |= kSampleUncut;
          }
        },
        256);
  }
  // Pass 2, with the uncut flags set (nothing below changes them): uncut area and max, inexact
  // count, the histogram, the count of scallop seed candidates and their largest deviation.
  const int bins = 64;
  if (!S.empty()) {
    m.histMin = histLo;
    m.histBin = histHi > histLo ? (histHi - histLo) / bins : 1e-6;
    m.histCounts.assign(bins, 0);
  }
  struct BlockB {
    size_t inexact = 0, nFin = 0, nSeed = 0;
    double seedMax = 0;
    std::vector<size_t> uncut;
    std::vector<uint64_t> hist;
  };
  std::vector<BlockB> blkB(nBlk);
  forBlocks(nS, [&](size_t bi, size_t i0, size_t i1) {
    BlockB B;  // a local, moved in once (see pass1)
    B.hist.assign(size_t(bins), 0);
    for (size_t i = i0; i < i1; ++i) {
      const uint8_t f = col.flags[i];
      const double d = col.dev[i];
      if (f & kSampleInexact) ++B.inexact;
      if (f & kSampleUncut) {
        B.uncut.push_back(i);
      } else {
        ++B.nFin;
        if (d > 0) {
          ++B.nSeed;
          B.seedMax = std::max(B.seedMax, d);
        }
      }
      ++B.hist[size_t(std::clamp(int((d - histLo) / m.histBin), 0, bins - 1))];
    }
    blkB[bi] = std::move(B);
  });
  size_t nFin = 0, nSeed = 0;
  double seedMax = 0;
  for (BlockB& B : blkB) {
    nFin += B.nFin;
    nSeed += B.nSeed;
    seedMax = std::max(seedMax, B.seedMax);
    m.inexactSamples += B.inexact;
    for (const size_t i : B.uncut) {
      m.uncutArea += S[i].weight;
      m.uncutMax = std::max(m.uncutMax, S[i].deviation);
    }
    for (int k = 0; k < bins; ++k) m.histCounts[size_t(k)] += B.hist[size_t(k)];
  }
  // With no uncut sample the residual and scallop statistics are the same.
  const bool anyUncut = nFin < nS;
  // Scallop seed candidates (finished, deviation > 0): the kSeedPool largest as (−deviation,
  // index), found by a count-weighted selection of the cut-off rather than a list of all of them.
  std::vector<std::pair<double, size_t>> seedCand;
  {
    constexpr size_t kSeedPool = 20000;  // pickSeeds looks at no more
    auto isSeed = [&](size_t i) { return !(col.flags[i] & kSampleUncut) && col.dev[i] > 0; };
    double from = 0;  // candidates with deviation ≥ from (all of them when there are few)
    if (nSeed > kSeedPool)
      from = -weightedSelect(
          nS, isSeed, [&](size_t i) { return -col.dev[i]; }, [](size_t) { return 1.0; }, -seedMax,
          0.0, double(kSeedPool), -seedMax);
    std::vector<std::vector<std::pair<double, size_t>>> part(nBlk);
    forBlocks(nS, [&](size_t bi, size_t i0, size_t i1) {
      for (size_t i = i0; i < i1; ++i)
        if (isSeed(i) && col.dev[i] >= from) part[bi].emplace_back(-col.dev[i], i);
    });
    for (const auto& q : part) seedCand.insert(seedCand.end(), q.begin(), q.end());
  }
  m.phases.uncut = since(tPhase);
  tPhase = Clock::now();

  // Gouge regions: connected components of gouging samples (links up to 2 spacings).
  std::vector<size_t> seeds;                      // scallop peak seeds
  std::vector<std::pair<Vec3d, double>> peakRef;  // their refined peaks
  {
    std::vector<int> comp;
    const int nc = components(S, gouging, 2.0 * h, comp);
    m.gouges.resize(static_cast<size_t>(nc));
    std::vector<std::map<uint32_t, double>> movesOf(static_cast<size_t>(nc));
    std::vector<size_t> deepest(static_cast<size_t>(nc), 0);
    for (size_t g = 0; g < gouging.size(); ++g) {
      const SurfaceSample& s = S[gouging[g]];
      GougeRegion& r = m.gouges[size_t(comp[g])];
      const double d = -s.deviation;
      r.area += s.weight;
      r.volume += s.weight * d;
      ++r.samples;
      if (d > r.depth) {
        r.depth = d;
        r.at = s.p;
        r.normal = s.n;
        deepest[size_t(comp[g])] = gouging[g];
      }
      if (s.move != kNoMove) {
        double& md = movesOf[size_t(comp[g])][s.move];
        md = std::max(md, d);
      }
    }
    // Refine the deepest regions' bottoms (a dimple between samples).
    std::vector<size_t> order(static_cast<size_t>(nc));
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(),
              [&](size_t a, size_t b) { return m.gouges[a].depth > m.gouges[b].depth; });
    std::vector<std::pair<Vec3d, double>> refined(static_cast<size_t>(nc));
    std::atomic<size_t> evals{0};
    const int64_t nRef = std::min<int64_t>(int64_t(order.size()), opts.refineGouges);
    // The gouge bottoms and the scallop peaks (used further below) are searched together
    // (refineAll: in lockstep over all threads).
    seeds = pickSeeds(S, seedCand, opts.refinePeaks, 3 * h);
    {
      std::vector<std::pair<const SurfaceSample*, double>> jobs;
      for (int64_t k = 0; k < nRef; ++k) jobs.emplace_back(&S[deepest[order[size_t(k)]]], -1.0);
      for (const size_t sd : seeds) jobs.emplace_back(&S[sd], 1.0);
      size_t e = 0;
      const auto found = refineAll(jobs, h, e);
      evals += e;
      for (int64_t k = 0; k < nRef; ++k) refined[order[size_t(k)]] = found[size_t(k)];
      peakRef.assign(found.begin() + std::ptrdiff_t(nRef), found.end());
    }
    for (int64_t k = 0; k < nRef; ++k) {
      const size_t r = order[size_t(k)];
      const double d = -refined[r].second;
      if (d > m.gouges[r].depth) {
        m.gouges[r].depth = d;
        m.gouges[r].at = refined[r].first;
        const PointDeviation pd = deviation(refined[r].first, m.gouges[r].normal, scratch());
        if (pd.move != kNoMove) {
          double& md = movesOf[r][pd.move];
          md = std::max(md, d);
        }
      }
    }
    m.refinedEvaluations += evals;
    for (size_t r = 0; r < size_t(nc); ++r) {
      std::vector<std::pair<double, uint32_t>> ms;
      for (const auto& [mv, d] : movesOf[r]) ms.emplace_back(-d, mv);
      std::sort(ms.begin(), ms.end());
      for (const auto& [d, mv] : ms) {
        m.gouges[r].moves.push_back(mv);
        const int line = moves[mv].line;
        if (std::find(m.gouges[r].lines.begin(), m.gouges[r].lines.end(), line) ==
            m.gouges[r].lines.end())
          m.gouges[r].lines.push_back(line);
      }
    }
    std::sort(m.gouges.begin(), m.gouges.end(),
              [](const GougeRegion& a, const GougeRegion& b) { return a.depth > b.depth; });
    for (const GougeRegion& r : m.gouges) {
      m.gougeMax = std::max(m.gougeMax, r.depth);
      m.gougeVolume += r.volume;
    }
    // The list holds the regions deeper than max(gougeTolerance, uncertainty) only: shallower ones
    // (thousands of 0.0003 mm planner dips) cannot be told from measurement error and would flood
    // the report. gougeMax and gougeVolume still count them.
    const double listFrom = std::max(opts.gougeTolerance, m.uncertainty);
    for (const GougeRegion& r : m.gouges)
      if (!(r.depth > listFrom)) unlistedGougeMax = std::max(unlistedGougeMax, r.depth);
    m.gouges.erase(std::find_if(m.gouges.begin(), m.gouges.end(),
                                [&](const GougeRegion& r) { return !(r.depth > listFrom); }),
                   m.gouges.end());
  }
  m.phases.gouge = since(tPhase);
  tPhase = Clock::now();
  // Exact confirmation of the worst findings, voxel-free.
  bool refuted = false;
  for (size_t r = 0; r < m.gouges.size() && int(r) < opts.confirmWorst; ++r) {
    GougeRegion& g = m.gouges[r];
    const PointDeviation e = exactDeviation(g.at, g.normal, g.depth + 4 * v);
    g.exactDepth = std::max(0.0, -e.deviation);
    // Not finding material along the whole range is fine when the depth below the surface (the
    // correction) is what bounds it.
    const double range = g.depth + 4 * v;
    g.confirmed =
        (e.exact || g.exactDepth < range - v) && std::abs(g.exactDepth - g.depth) <= m.uncertainty;
    // Refuted: the voxel-free check finds the stock there, exactly (material at the deepest
    // point, no cut within the uncertainty): the attribution's reading was wrong (a bracket on a
    // blank face beside the sample), not the cut. Such a region is dropped and no longer counts
    // in the maximum and the volume (a one-sample 5 µm "gouge" on the steps relief, exact 0).
    if (e.exact && e.deviation >= 0 && g.depth > m.uncertainty) {
      m.gougeVolume -= g.volume;
      g.depth = -1;  // marked; removed below
      refuted = true;
      ++m.refutedGouges;
    }
  }
  if (refuted) {
    m.gouges.erase(std::remove_if(m.gouges.begin(), m.gouges.end(),
                                  [](const GougeRegion& r) { return r.depth < 0; }),
                   m.gouges.end());
    m.gougeMax = unlistedGougeMax;
    for (const GougeRegion& r : m.gouges) m.gougeMax = std::max(m.gougeMax, r.depth);
    m.gougeVolume = std::max(0.0, m.gougeVolume);
  }

  m.phases.confirm = since(tPhase);
  tPhase = Clock::now();
  // Residual and scallop statistics, the refined scallop peaks judged.
  {
    const std::vector<std::pair<Vec3d, double>>& ref = peakRef;  // searched with the gouges
    if (anyUncut) m.residual = weightedStats(col, [](size_t) { return true; });
    m.scallop = weightedStats(col, [&](size_t i) { return !(col.flags[i] & kSampleUncut); });
    if (!anyUncut) m.residual = m.scallop;
    double scMax = m.scallop.max;
    for (const size_t sd : seeds)
      if (S[sd].deviation >= scMax) m.scallopPeakAt = S[sd].p;
    // A refined peak beyond the limit next to uncut samples belongs to that uncut region (the
    // search climbed out of the finished surface), not to the scallop.
    std::unique_ptr<SampleGrid> grid;
    for (size_t k = 0; k < ref.size(); ++k) {
      const auto& [p, val] = ref[k];
      if (!(val > scMax)) continue;
      if (val > opts.scallopLimit) {
        if (!grid) grid = std::make_unique<SampleGrid>(S, 2 * h);
        const Vec3d q = p;
        const bool nearUncut = grid->any(q, [&](size_t i) {
          return (S[i].flags & kSampleUncut) && (S[i].p - q).norm() <= 2 * h;
        });
        if (nearUncut) continue;
        // Nor one the tool that cut it cannot reach (it climbed into an inner corner).
        const Vec3d& sn = S[seeds[k]].n;
        if (!accessible(p, sn, deviation(p, sn, scratch()).move)) continue;
      }
      scMax = val;
      m.scallopPeakAt = p;
    }
    m.scallop.max = scMax;
    if (scMax > m.residual.max) {
      m.residual.max = scMax;
      m.residualPeakAt = m.scallopPeakAt;
    }
  }

  m.phases.residual = since(tPhase);
  tPhase = Clock::now();
  // The histogram was counted in the second pass above.
  m.phases.histogram = since(tPhase);
  return m;
}

Measurer::Measurer(const Stock& stock, const gcode::MoveList& moves,
                   const std::map<int, Cutter>& tools, SdfFn blank, const Mesh& part,
                   const MeasureOptions& opts)
    : impl_(std::make_unique<Impl>(stock, moves, tools, std::move(blank), part, opts)) {}

Measurer::~Measurer() = default;

PointDeviation Measurer::deviation(const Vec3d& p, const Vec3d& n) const {
  return impl_->deviation(p, n, scratch());
}

PointDeviation Measurer::alongNormal(const Vec3d& p, const Vec3d& n) const {
  return impl_->alongNormal(p, n, scratch());
}

PointDeviation Measurer::alongNormalBounded(const Vec3d& p, const Vec3d& n, int maxMoves,
                                            int maxPrims, bool* overflow) const {
  std::vector<uint32_t> mv(2 * size_t(maxMoves));
  std::vector<double> d(2 * size_t(maxPrims));
  std::vector<uint32_t> pi(2 * size_t(maxPrims));
  detail::SpanScratch s;
  detail::bindScratch(s, mv.data(), maxMoves, d.data(), pi.data(), maxPrims);
  const detail::V3 P{p.x(), p.y(), p.z()}, N{n.x(), n.y(), n.z()};
  const PointDeviation r =
      impl_->withEval([&](const auto& e) { return Impl::toPoint(e.alongNormal(P, N, s)); });
  if (overflow) *overflow = s.overflow;
  return r;
}

PointDeviation Measurer::exactDeviation(const Vec3d& p, const Vec3d& n, double range) const {
  return impl_->exactDeviation(p, n, range);
}

SampleVector Measurer::sampleSurface(double* spacing) const {
  return impl_->sampleSurface(spacing);
}

Measurement Measurer::run() const { return impl_->run(); }

double Measurer::uncertainty() const { return impl_->uncertainty(); }

}  // namespace voxcam::simulator
