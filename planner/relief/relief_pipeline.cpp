#include "planner/relief/relief_pipeline.h"

#include <chrono>
#include <cmath>
#include <memory>
#include <optional>

#include "core/cutter.h"
#include "core/errors.h"
#include "core/progress.h"
#include "planner/path_template.h"
#include "planner/relief/arch.h"
#include "planner/relief/bspline_surface.h"
#include "planner/relief/chord_step.h"
#include "planner/relief/cylinder_cl.h"
#include "planner/relief/cylinder_mesh.h"
#include "planner/relief/flat_cl.h"
#include "planner/relief/heights.h"
#include "planner/relief/relief_link.h"
#include "planner/relief/relief_part.h"
#include "planner/relief/relief_roughing.h"
#include "planner/relief/smoothing.h"

namespace voxcam::relief {

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

void parseGrid(const std::string& s, int& nu, int& nv) {
  nu = nv = 0;
  if (s.empty()) return;
  const size_t x = s.find_first_of("xX");
  try {
    size_t a = 0, b = 0;
    if (x == std::string::npos) throw 0;
    nu = std::stoi(s.substr(0, x), &a);
    nv = std::stoi(s.substr(x + 1), &b);
    if (a != x || b != s.size() - x - 1) throw 0;
  } catch (...) {
    throw UsageError("bad control grid '" + s + "' (expected NUxNV, e.g. 200x150)",
                     "--surface-grid");
  }
  if (nu < 4 || nv < 4)
    throw UsageError("the control grid needs at least 4x4 points", "--surface-grid");
}

// Dense passes of one tool over the field, flat or wrapped.
std::vector<std::vector<Vec3d>> clPasses(const ReliefPlan& plan, const Cutter& c, double stepover,
                                         PassDir dir, WrapMode wrap, const char* label,
                                         bool progress, size_t& dense,
                                         const CylinderBallDrop* drop = nullptr) {
  PassOptions po;
  po.stepover = stepover;
  po.dir = dir;
  const FieldGrid& f = plan.field;
  const double across = dir == PassDir::U ? f.vEnd() - f.v0 : f.xEnd() - f.x0;
  const double along = dir == PassDir::U ? f.nx : f.nv + 1;
  std::optional<Progress> prog;
  if (progress) {
    prog.emplace(label, uint64_t((std::ceil(across / stepover) + 1) * along));
    po.progress = &*prog;
  }
  auto passes =
      plan.cylinder ? cylinderClPasses(f, plan.radius, c, po, wrap, drop) : flatClPasses(f, c, po);
  for (const auto& p : passes) dense += p.size();
  return passes;
}

// Moves that turn A are kept to at most kMaxTurnDeg each: exact in joint space whatever their
// length, but short moves keep G93 feeds and look-ahead meaningful on every controller.
constexpr double kMaxTurnDeg = 5;
// A move between exact CL poses may come this close (mm) into the mesh before it is split: well
// under the simulator's resolution (about 0.02 voxel). The check sees the ball only, not the
// flute flank above its equator: on one-pixel steps a steep climb between split points can let
// the flank clip a wall top (6.6 µm in the simulator at 5e-4, 0.5 µm at 2e-4); see the notes.
constexpr double kMoveGougeTol = 2e-4;

void thin(std::vector<std::vector<Vec3d>>& passes, const ReliefPlan& plan, int axis, double tol,
          size_t& kept) {
  int maxRun = 4096;
  if (plan.cylinder && axis == 1)
    maxRun = std::max(1, int(plan.radius * degToRad(kMaxTurnDeg) / plan.field.sv));
  parallelFor(
      int64_t(passes.size()),
      [&](int64_t k) {
        passes[size_t(k)] = selectChordPoints(passes[size_t(k)], axis, tol, maxRun);
      },
      8);
  for (const auto& p : passes) kept += p.size();
}

}  // namespace

ReliefPlan planRelief(const cv::Mat& gray, const ReliefJobOptions& o) {
  const auto t0 = Clock::now();
  ReliefPlan plan;
  ReliefStats& st = plan.stats;
  if (o.tool.empty()) throw UsageError("a finishing tool is required", "--tool");
  const Cutter finish = Cutter::parse(o.tool);
  std::unique_ptr<Cutter> rough;
  if (!o.roughTool.empty()) rough = std::make_unique<Cutter>(Cutter::parse(o.roughTool));
  if (!(o.chordTol > 0)) throw UsageError("chord tolerance must be positive", "--chord-tol");
  if (!(o.safeZ > 0)) throw UsageError("safe Z must be above the top surface (> 0)", "--safe-z");
  if (!(o.feed > 0) || !(o.plungeFeed > 0) || !(o.rpm > 0))
    throw UsageError("feeds and spindle speed must be positive", "--feed");
  if (o.direction != "u" && o.direction != "v")
    throw UsageError("direction must be u or v", "--direction");
  const PassDir dir = o.direction == "u" ? PassDir::U : PassDir::V;
  const int axis = dir == PassDir::U ? 0 : 1;
  const WrapMode wrap = parseWrap(o.wrap);
  const SmoothSpec smooth = parseSmooth(o.smooth);
  int nu = 0, nv = 0;
  parseGrid(o.surfaceGrid, nu, nv);

  double stepover = o.stepover;
  if (o.scallop) stepover = planner::intervalFromScallop(finish, *o.scallop);
  if (!(stepover > 0)) throw UsageError("give --stepover S or --scallop H", "--stepover");
  st.stepover = stepover;

  // Size and wrap.
  plan.cylinder = o.cylinderRadius.has_value();
  HeightOptions ho;
  ho.width = o.width;
  ho.height = o.height.value_or(0);
  ho.depth = o.depth;
  ho.gamma = o.gamma;
  ho.invert = o.invert;
  if (plan.cylinder) {
    plan.radius = *o.cylinderRadius;
    if (!(plan.radius > 0))
      throw UsageError("cylinder radius must be positive", "--cylinder-radius");
    if (!(o.depth < plan.radius))
      throw UsageError("depth must be less than the cylinder radius", "--depth");
    const double turn = 2 * kPi * plan.radius;
    if (o.fullWrap) {
      ho.height = turn;
    } else {
      const double h = ho.height > 0 ? ho.height : o.width * gray.rows / gray.cols;
      if (h > turn * (1 + 1e-9))
        throw UsageError("the image spans " + std::to_string(radToDeg(h / plan.radius)) +
                             " degrees around the cylinder, more than 360 (use --full-wrap or a "
                             "smaller --width)",
                         "--cylinder-radius");
    }
  } else if (o.fullWrap) {
    throw UsageError("--full-wrap needs --cylinder-radius", "--full-wrap");
  }

  // 1–5 in a scope: each big intermediate is freed as soon as the next step has it.
  {
    auto t = Clock::now();
    const double pixelMm = o.width / gray.cols;
    ReliefGrid g;
    {
      const cv::Mat smoothed = smoothGray(gray, smooth, pixelMm);
      st.smoothS = since(t);
      t = Clock::now();
      g = grayToHeights(smoothed, ho);
    }
    if (!o.arch.empty()) g = applyArch(g, parseArch(o.arch));
    st.heightsS = since(t);
    st.cols = g.cols;
    st.rows = g.rows;
    st.width = g.width;
    st.height = g.height;
    st.depth = o.depth;

    // 4–5. B-spline surface and the fine grid.
    t = Clock::now();
    const double lo = g.minZ(), hi = g.maxZ();
    const double dx = g.dx, dy = g.dy, width = g.width, height = g.height;
    const BSplineSurface surf = BSplineSurface::fit(g, nu, nv);
    g = ReliefGrid();
    st.splineS = since(t);
    t = Clock::now();
    const double spacing = o.gridSpacing > 0 ? o.gridSpacing : std::min(dx, dy);
    const bool periodic = plan.cylinder && std::abs(height - 2 * kPi * plan.radius) < 1e-9 * height;
    plan.field = plan.cylinder ? cylinderField(surf, spacing, periodic, lo, hi)
                               : flatField(surf, spacing, lo, hi);
    st.gridSpacing = plan.field.sx;
    // Curvature summary on a coarse lattice (the chord rule itself works on the CL curve).
    for (int j = 1; j < 32; ++j)
      for (int i = 1; i < 32; ++i) {
        const double x = width * i / 32, y = height * j / 32;
        st.maxCurvature =
            std::max(st.maxCurvature,
                     std::abs(surf.normalCurvature(x, y, dir == PassDir::U, dir == PassDir::V)));
      }
    st.fieldS = since(t);
  }
  plan.partBottom = double(plan.field.minZ()) - o.baseThickness;

  LinkSpec ls;
  ls.cylinder = plan.cylinder;
  ls.radius = plan.radius;
  ls.top = plan.cylinder ? plan.radius : std::max(0.0, double(plan.field.maxZ()));
  ls.clearance = std::min(1.0, o.safeZ);
  gcode::Toolpath& tp = plan.toolpath;
  tp.name = o.imagePath.empty() ? "relief" : o.imagePath;
  tp.safeZ = ls.top + o.safeZ;
  int toolNo = 1;

  // 7. Roughing.
  auto t = Clock::now();
  if (rough) {
    const double rs = o.roughStepover > 0 ? o.roughStepover : 0.4 * rough->diameter();
    auto cl = clPasses(plan, *rough, rs, dir, wrap, "relief rough", o.progress, st.roughDense);
    RoughingSpec rsp;
    rsp.top = ls.top;
    rsp.stepdown = o.stepdown;
    rsp.allowance = o.allowance;
    auto passes = roughingLevels(cl, axis, rsp);
    thin(passes, plan, axis, o.chordTol, st.roughPoints);
    st.roughPasses = passes.size();
    gcode::Operation op;
    op.name = "rough";
    op.tool = toolNo++;
    op.toolSpec = o.roughTool;
    op.feed = o.feed;
    op.plungeFeed = o.plungeFeed;
    op.spindle = o.rpm;
    op.rotary = plan.cylinder;
    op.points = linkReliefPasses(passes, ls);
    if (!op.points.empty()) tp.operations.push_back(std::move(op));
    st.roughS = since(t);
  }

  // 6. Finishing. Exact wrap with a ball: CL points from the exact drop onto the --part-out mesh
  // itself, and after thinning every move checked against it (split where it would cut in).
  t = Clock::now();
  std::optional<CylinderBallDrop> drop;
  if (plan.cylinder && usesMeshDrop(finish, wrap))
    drop.emplace(cylinderSurface(plan.field, plan.radius), finish.radius());
  auto passes = clPasses(plan, finish, stepover, dir, wrap, "relief finish", o.progress,
                         st.finishDense, drop ? &*drop : nullptr);
  st.finishS = since(t);
  t = Clock::now();
  thin(passes, plan, axis, o.chordTol, st.finishPoints);
  if (drop) {
    parallelFor(
        int64_t(passes.size()),
        [&](int64_t k) {
          passes[size_t(k)] = refineCylinderPass(passes[size_t(k)], *drop, kMoveGougeTol);
        },
        1);
    st.finishPoints = 0;
    for (const auto& p : passes) st.finishPoints += p.size();
  }
  zigzag(passes);
  st.finishPasses = passes.size();
  gcode::Operation op;
  op.name = "finish";
  op.tool = toolNo;
  op.toolSpec = o.tool;
  op.feed = o.feed;
  op.plungeFeed = o.plungeFeed;
  op.spindle = o.rpm;
  op.rotary = plan.cylinder;
  op.points = linkReliefPasses(passes, ls);
  tp.operations.push_back(std::move(op));
  st.chordS = since(t);
  st.totalS = since(t0);
  return plan;
}

Mesh reliefPartMesh(const ReliefPlan& plan) {
  return plan.cylinder ? cylinderPartMesh(plan.field, plan.radius)
                       : flatPartMesh(plan.field, plan.partBottom);
}

}  // namespace voxcam::relief

#include <sys/mman.h>

#include <cstdlib>

namespace voxcam::relief {

void reserveHugePageHeap(size_t bytes) {
  void* p = std::malloc(bytes);
  if (!p) return;
  const uintptr_t page = uintptr_t(2) << 20;
  const uintptr_t a = (reinterpret_cast<uintptr_t>(p) + page - 1) & ~(page - 1);
  const uintptr_t b = (reinterpret_cast<uintptr_t>(p) + bytes) & ~(page - 1);
  if (b > a) madvise(reinterpret_cast<void*>(a), b - a, MADV_HUGEPAGE);
  std::free(p);
}

}  // namespace voxcam::relief
