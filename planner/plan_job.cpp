#include "planner/plan_job.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <future>
#include <memory>

#include "core/blank_spec.h"
#include "core/cutter.h"
#include "core/errors.h"
#include "core/mesh_check.h"
#include "core/progress.h"
#include "core/surface_solid.h"
#include "planner/gouge_free.h"
#include "planner/linking.h"
#include "planner/machining_plane.h"
#include "planner/mesh_drop.h"
#include "planner/roughing.h"

namespace voxcam::planner {

namespace {

double seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// What the rays see of a box stock: its top face over its plan footprint (edges included), NaN
// beside it; at most zTop (a ray that starts inside reports its start). Exact, where a voxel model
// of the box and its cast rounded the top by up to a byte step (w/128) and lowered the rim within
// a voxel of the walls; and building that model (every voxel near all six faces) cost 0.3 s of a
// 1M-triangle plan on two cores, for a height map known in closed form.
HeightMap boxTop(const Aabb& b, const HeightMap& layout, double zTop) {
  HeightMap out = layout;
  const float top = float(std::min(b.max.z(), zTop));
  parallelFor(
      out.ny,
      [&](int64_t j) {
        for (int i = 0; i < out.nx; ++i) {
          const Vec2d p = out.position(i, int(j));
          const bool in = p.x() >= b.min.x() && p.x() <= b.max.x() && p.y() >= b.min.y() &&
                          p.y() <= b.max.y();
          out.at(i, int(j)) = in ? top : std::numeric_limits<float>::quiet_NaN();
        }
      },
      16);
  return out;
}

}  // namespace

gcode::PostDialect parsePostDialect(const std::string& s) {
  if (s == "linuxcnc") return gcode::PostDialect::LinuxCNC;
  if (s == "grbl") return gcode::PostDialect::Grbl;
  if (s == "fanuc") return gcode::PostDialect::Fanuc;
  throw UsageError("unknown post '" + s + "' (expected linuxcnc, grbl or fanuc)", "--post");
}

// Steps between CL points steeper than this (63°) become vertical + horizontal moves
// (linking.h staircaseSteepSteps): a chord over a drop-off would cut its edge.
constexpr double kSteepSlope = 2.0;

PlanResult planMesh(const Mesh& part, const PlanOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  PlanResult res;
  PlanStats& st = res.stats;
  st.backend = resolveBackend(o.backend);
  st.triangles = part.size();
  if (o.finishTool.empty()) throw UsageError("a finishing tool is required", "--finish");
  const Cutter finish = Cutter::parse(o.finishTool);
  checkPartFitsTool(part.bounds(), finish.diameter(), o.partPath.empty() ? "--part" : o.partPath);
  std::unique_ptr<Cutter> rough;
  if (!o.roughTool.empty()) {
    rough = std::make_unique<Cutter>(Cutter::parse(o.roughTool));
    if (!(o.stepdown > 0)) throw UsageError("roughing needs --stepdown > 0", "--stepdown");
    if (!(o.roughStepover > 0)) throw UsageError("roughing needs --rough-stepover > 0", "--rough-stepover");
    if (!(o.allowance >= 0)) throw UsageError("allowance must not be negative", "--allowance");
  }
  double interval = o.stepover;
  if (!(interval > 0)) {
    if (!(o.scallop > 0)) throw UsageError("give --stepover S or --scallop H", "--stepover");
    interval = intervalFromScallop(finish, o.scallop);
  }
  st.finishInterval = interval;
  if (!(o.feed > 0) || !(o.plungeFeed > 0) || !(o.spindle > 0))
    throw UsageError("feeds and spindle speed must be positive", "--feed");

  StepLaps lap(st.steps);  // stats.steps: the wall time of each step below
  lap("setup");
  // --progress: a line per step as it ends (the user sees where a long plan spends its time).
  const bool say = o.progress && progressMode() != ProgressMode::Quiet;
  const auto report = [&](const char* step, double sec) {
    if (say) std::fprintf(stderr, "voxcam: plan %-19s %8.3f s\n", step, sec);
  };

  // On CUDA the host mostly waits while the device voxelizes and casts: the mesh structures the
  // finishing needs (the plan-view buckets of the mesh re-cast and of the exact drop) are built
  // meanwhile on another thread. On the CPU they would only compete for the same cores, so there
  // they are built where they are needed. The futures are declared after `finish` and `part`'s
  // uses, so they are joined (dropAhead's destructor waits) before anything they read goes away.
  // One thread builds both, the re-cast's buckets first (needed right after the part's cast),
  // then the exact drop's (needed only after the finishing raster): two threads, each with its
  // own OpenMP team, oversubscribed the cores the voxelizer's host side needs, and the re-cast
  // waited for its buckets.
  const bool overlap = st.backend == Backend::Cuda;
  const bool wantMeshDrop = o.meshDrop && MeshDrop::supports(finish);
  std::promise<std::unique_ptr<MeshHeights>> heightsReady;
  std::future<std::unique_ptr<MeshHeights>> heightsAhead;
  std::future<std::unique_ptr<MeshDrop>> dropAhead;
  if (overlap && o.meshHeights) heightsAhead = heightsReady.get_future();
  if (overlap && (o.meshHeights || wantMeshDrop))
    dropAhead = std::async(std::launch::async, [&, heights = o.meshHeights, drop = wantMeshDrop] {
      if (heights) {
        try {
          heightsReady.set_value(std::make_unique<MeshHeights>(part));
        } catch (...) {
          heightsReady.set_exception(std::current_exception());
        }
      }
      if (!drop) return std::unique_ptr<MeshDrop>();
      auto d = std::make_unique<MeshDrop>(part, finish);
      d->prepareDevice();  // the tables' upload overlaps the voxelizer too
      return d;
    });
  // The MeshDrop for the exact drop: the one built ahead where there is one, else built now.
  const auto takeMeshDrop = [&] {
    std::unique_ptr<MeshDrop> d = dropAhead.valid() ? dropAhead.get() : nullptr;
    return d ? std::move(d) : std::make_unique<MeshDrop>(part, finish);
  };

  // 1. The stock's extent: the blank's box or mesh; default the part's box, 1 mm above its top.
  const Aabb pbox = part.bounds();
  Aabb sbox;
  std::unique_ptr<Mesh> blankMesh;
  if (o.blank.empty()) {
    sbox = pbox;
    sbox.max.z() += 1.0;
  } else {
    const BlankSpec b = BlankSpec::parse(o.blank);
    if (b.kind == BlankSpec::Cylinder)
      throw UsageError("a cylinder blank needs the 4-axis planner; 'voxcam plan' is 3-axis", "--blank");
    if (b.kind == BlankSpec::Box) sbox = b.box;
    if (b.kind == BlankSpec::Mesh) {
      blankMesh = std::make_unique<Mesh>(loadMesh(b.meshPath));
      sbox = blankMesh->bounds();
    }
  }

  // 2. Machining plane above both, bounded by the part box grown by the largest tool radius.
  const double reach = std::max(finish.radius(), rough ? rough->radius() + o.allowance : 0.0);
  Aabb all = pbox;
  all.extend(sbox);
  Aabb bound = pbox;
  bound.max.z() = all.max.z();
  const MachiningPlane plane = MachiningPlane::above(bound, 1.0, reach + o.voxel);
  const double spacing = o.raySpacing > 0 ? o.raySpacing : o.voxel;
  RaycastOptions ro;
  ro.backend = st.backend;

  // 3. Voxel model of the part, and the height maps of part and stock: a mesh blank is voxelized
  //    and cast like the part; a box's top is known exactly (boxTop).
  VoxelizeOptions vo;
  vo.voxel = o.voxel;
  vo.method = o.voxelizeMethod;
  vo.backend = st.backend;
  vo.hostCopy = false;  // on CUDA the grids are only cast, on the device where they are made
  auto t = std::chrono::steady_clock::now();
  const SdfGrid partGrid = voxelize(part, vo);
  st.voxelizeS = seconds(t);
  lap("voxelize");
  report("voxelize", st.voxelizeS);

  t = std::chrono::steady_clock::now();
  const HeightMap layout = rayGrid(plane, spacing);
  HeightMap partTop = castHeightMap(partGrid, plane, layout, ro);
  lap("cast part");
  if (o.meshHeights) {
    if (heightsAhead.valid()) {
      const std::unique_ptr<MeshHeights> hits = heightsAhead.get();
      lap("mesh buckets (wait)");
      refineHeightsOnMesh(partTop, *hits, plane.p0.z() + 1.0);
    } else {
      refineHeightsOnMesh(partTop, part, plane.p0.z() + 1.0, st.backend);
    }
    lap("mesh re-cast");
  }
  const HeightMap stockTop = blankMesh
                                 ? castHeightMap(voxelize(*blankMesh, vo), plane, layout, ro)
                                 : boxTop(sbox, layout, plane.p0.z());
  st.raycastS = seconds(t);
  lap("stock top");
  report("ray casts", st.raycastS);
  const double floorZ = pbox.min.z();
  const double stockTopZ = std::isnan(stockTop.maxValue()) ? pbox.max.z() : stockTop.maxValue();
  const double safeZ = std::isnan(o.safeZ) ? stockTopZ + 5.0 : o.safeZ;
  if (safeZ <= stockTopZ)
    throw UsageError("safe Z " + std::to_string(safeZ) + " is not above the stock top " +
                         std::to_string(stockTopZ), "--safe-z");

  gcode::Toolpath& tp = res.toolpath;
  tp.name = o.partPath.empty() ? "part" : o.partPath;
  tp.safeZ = safeZ;
  LinkOptions lo;
  lo.safeZ = safeZ;
  lo.rampAngleDeg = o.rampAngleDeg;
  lo.chordTol = o.chordTol;

  const DropKernel finishKernel = makeDropKernel(finish, spacing, o.sub);
  lap("finish drop kernel");
  // Drops see walls guarded (gouge_free.h, guarantee (3)): steeper than atan(2) ≈ 63°.
  const HeightMap partSafe = guardSteepJumps(partTop, 2 * spacing);
  lap("wall guard");
  const DropMap finishPart(partSafe, finishKernel);
  lap("finish drop map");
  // The stock as the finishing tool sees it (lowered by roughing below).
  std::unique_ptr<DropKernel> roughKernel, roughGrownKernel;
  std::unique_ptr<DropMap> roughStock;
  int toolNo = 1;

  // 4. Roughing.
  if (rough) {
    t = std::chrono::steady_clock::now();
    roughKernel = std::make_unique<DropKernel>(makeDropKernel(*rough, spacing, o.sub));
    roughGrownKernel = std::make_unique<DropKernel>(makeDropKernel(*rough, spacing, o.sub, o.allowance));
    const DropMap partGrown(partSafe, *roughGrownKernel);
    roughStock = std::make_unique<DropMap>(stockTop, *roughKernel);
    RoughingOptions rop;
    rop.stepdown = o.stepdown;
    rop.stepover = o.roughStepover;
    rop.angleDeg = o.angleDeg;
    rop.milling = o.milling;
    std::vector<double> entryTops;
    auto passes = roughingPasses(partGrown, *roughStock, floorZ, rop, st.backend, &entryTops);
    for (auto& p : passes) {
      staircaseSteepSteps(p, kSteepSlope);
      removeCollinear(p, o.chordTol);
      st.roughPoints += p.size();
    }
    DropRequest dr;
    dr.part = &partGrown;
    dr.floorZ = floorZ;
    LinkOptions rl = lo;
    rl.maxStayDown = 2 * o.roughStepover;
    gcode::Operation op;
    op.name = "rough";
    op.tool = toolNo++;
    op.toolSpec = o.roughTool;
    op.feed = std::isnan(o.roughFeed) ? o.feed : o.roughFeed;
    op.plungeFeed = o.plungeFeed;
    op.spindle = o.spindle;
    op.points = linkPasses(passes, dr, roughStock.get(), rl, &entryTops);
    tp.operations.push_back(std::move(op));
    st.roughS = seconds(t);
    lap("roughing");
    report("roughing", st.roughS);
  }

  // 5. Finishing over the part silhouette grown by the tool radius.
  t = std::chrono::steady_clock::now();
  const HeightMap stockNow = roughStock ? roughStock->heightMap() : stockTop;
  const DropMap finishStock(stockNow, finishKernel);
  lap("finish stock map");
  const Region region = silhouetteRegion(partTop, finish.radius());
  lap("region");
  FinishingOptions fo;
  fo.interval = interval;
  fo.angleDeg = o.angleDeg;
  fo.milling = o.milling;
  fo.maxDepth = o.finishMaxDepth;
  std::vector<std::vector<Vec3d>> passes;
  std::unique_ptr<MeshDrop> meshDrop;
  ContourTimes contourTimes;
  if (o.strategy == FinishStrategy::SteepAndShallow) {
    // The contours follow the exact drop on the mesh where there is one (steep_shallow.h).
    if (wantMeshDrop) {
      const auto tb = std::chrono::steady_clock::now();
      meshDrop = takeMeshDrop();
      st.meshBuildS = seconds(tb);
      lap("mesh drop tables");
    }
    SteepShallowOptions so;
    so.raster = fo;
    so.steepAngleDeg = o.steepAngleDeg;
    so.contourStep = o.contourStep;
    SteepShallowStats ss;
    passes = steepAndShallowPasses(partSafe, finish, finishPart, &finishStock, region, floorZ, so,
                                   st.backend, &ss, meshDrop.get());
    st.steepCells = ss.steepCells;
    st.contourPasses = ss.contourPasses;
    st.contourPoints = ss.contourPoints;
    st.rasterS = ss.rasterS;
    st.contourS = ss.contourS;
    st.contourDropS = ss.contour.meshS;
    contourTimes = ss.contour;
  } else {
    const auto tr = std::chrono::steady_clock::now();
    passes = finishingPasses(finishPart, &finishStock, region, floorZ, fo, st.backend);
    st.rasterS = seconds(tr);
  }
  lap("finishing passes");
  report("finish raster", st.rasterS);
  if (o.strategy == FinishStrategy::SteepAndShallow) {
    report("contours", st.contourS);
    report("  CL field", contourTimes.fieldS);
    report("  segments", contourTimes.segmentsS);
    report("  chains", contourTimes.chainsS);
    report("  on the mesh", contourTimes.placeS);
    report("  order", contourTimes.orderS);
  }
  if (wantMeshDrop) {
    // Guarantee (2) of gouge_free.h is first order at a ridge between rays: the exact drop on
    // the triangles closes it for the CL points whose cutter reaches a sharp cell.
    const auto tm = std::chrono::steady_clock::now();
    // A ball's smooth error on steep slopes is second order: sharpCells keeps only the steep
    // cells where it can exceed sharpTol (a flat end's rim keeps every steep cell).
    const double ballR = finish.kind() == CutterKind::Ball ? finish.radius() : 0.0;
    const std::vector<uint8_t> sharp = sharpCells(partTop, o.sharpTol, ballR);
    lap("sharp cells");
    if (std::find(sharp.begin(), sharp.end(), uint8_t(1)) != sharp.end()) {
      if (!meshDrop) meshDrop = takeMeshDrop();
      lap("mesh drop buckets (wait)");
      const MeshLiftStats ls = liftOnMesh(*meshDrop, partTop, sharp, passes, o.chordTol, st.backend);
      lap("lift on mesh");
      st.meshChecked = ls.checked;
      st.meshLifted = ls.lifted;
      st.meshInserted = ls.inserted;
      st.meshMaxLift = ls.maxLift;
      st.meshInDropS = ls.dropS;
    }
    st.meshDropS = seconds(tm);
    report("mesh drop", st.meshDropS);
  }
  st.finishS = seconds(t);
  t = std::chrono::steady_clock::now();
  parallelFor(int64_t(passes.size()), [&](int64_t k) {
    staircaseSteepSteps(passes[size_t(k)], kSteepSlope);
    removeCollinear(passes[size_t(k)], o.chordTol);
  }, 4);
  for (const auto& p : passes) st.finishPoints += p.size();
  lap("staircase, collinear");
  DropRequest dr;
  dr.part = &finishPart;
  dr.floorZ = floorZ;
  lo.maxStayDown = 2 * interval;
  lo.mesh = meshDrop.get();
  gcode::Operation op;
  op.name = "finish";
  op.tool = toolNo;
  op.toolSpec = o.finishTool;
  op.feed = o.feed;
  op.plungeFeed = o.plungeFeed;
  op.spindle = o.spindle;
  op.points = linkPasses(passes, dr, &finishStock, lo);
  tp.operations.push_back(std::move(op));
  st.linkS = seconds(t);
  lap("link");
  report("linking", st.linkS);
  st.totalS = seconds(t0);
  return res;
}

PlanResult planJob(const PlanOptions& o) {
  if (o.partPath.empty()) throw UsageError("--part is required", "--part");
  const auto t0 = std::chrono::steady_clock::now();
  const Mesh part = loadMesh(o.partPath);
  PlanResult r;
  try {
    r = planMesh(part, o);
  } catch (const InputError& e) {
    // An open surface single-valued in Z (a part exported without sides or bottom) is the solid
    // below it, as `verify` takes it (core/surface_solid.h). Tested only once the voxelizer has
    // found the mesh open, so a closed part pays nothing for it.
    if (std::string(e.what()).rfind("mesh is not closed", 0) != 0 || !isHeightFieldSurface(part))
      throw;
    if (progressMode() != ProgressMode::Quiet)
      std::fprintf(stderr,
                   "voxcam: the part is an open surface single-valued in Z: planned as the solid "
                   "below it\n");
    r = planMesh(solidBelowSurfaceOnBlank(part, o.blank, o.partPath), o);
  }
  r.toolpath.name = o.partPath;
  if (!o.outPath.empty()) {
    const auto t = std::chrono::steady_clock::now();
    gcode::PostOptions po;
    po.dialect = o.post;
    gcode::writeProgramFile(r.toolpath, po, o.outPath);
    r.stats.postS = seconds(t);
  }
  r.stats.totalS = seconds(t0);
  return r;
}

}  // namespace voxcam::planner
