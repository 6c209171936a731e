// Planner benchmarks (issue 4): a 100 × 100 × 50 mm freeform part from a generated ~1M-triangle
// height-field mesh at 0.1 mm voxels, a finishing raster of ~1M CL points with a 6 mm ball.
// Steps: voxelize, ray cast the part height map, gouge-free update, whole plan to G-code text; CPU
// (OpenMP) and CUDA when a device exists. VOXCAM_BENCH_PLAN_VOXEL and VOXCAM_BENCH_PLAN_CELLS
// (top-grid cells per side, 500 → 1M triangles) scale it down on small machines.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>
#include <memory>
#include <sstream>

#include "core/cuda_steps.h"
#include "core/parallel.h"
#include "core/voxelize.h"
#include "gcode/post.h"
#include "planner/gouge_free.h"
#include "planner/machining_plane.h"
#include "planner/mesh_drop.h"
#include "planner/path_template.h"
#include "planner/plan_job.h"
#include "planner/raycast_device.h"
#include "planner/roughing.h"
#include "planner/test_parts.h"
#include "tools/benchmarks/bench.h"

using namespace voxcam;
using namespace voxcam::planner;

namespace {

double envOr(const char* name, double fallback) {
  const char* v = std::getenv(name);
  return v ? std::atof(v) : fallback;
}

double freeform(double x, double y) {
  return 25 + 12 * std::sin(x / 11) * std::cos(y / 8) +
         6 * std::exp(-((x - 60) * (x - 60) + (y - 40) * (y - 40)) / 300) +
         2 * std::sin((x + y) / 5);
}

struct Ctx {
  double voxel = 0.1;
  Mesh mesh;
  std::unique_ptr<SdfGrid> grid;
  MachiningPlane plane;
  HeightMap layout, top;
  std::unique_ptr<DropKernel> kernel;
  std::unique_ptr<DropMap> map;
  std::vector<Vec3d> pts;
};

Ctx& ctx() {
  static Ctx c = [] {
    Ctx k;
    k.voxel = envOr("VOXCAM_BENCH_PLAN_VOXEL", 0.1);
    const int cells = int(envOr("VOXCAM_BENCH_PLAN_CELLS", 500));
    k.mesh = heightFieldMesh(freeform, 0, 100, 0, 100, cells, cells, 0.0);
    VoxelizeOptions o;
    o.voxel = k.voxel;
    k.grid = std::make_unique<SdfGrid>(voxelize(k.mesh, o));
    const Cutter ball = Cutter::ball(6);
    k.plane = MachiningPlane::above(k.mesh.bounds(), 1.0, ball.radius() + k.voxel);
    k.layout = rayGrid(k.plane, k.voxel);
    k.top = castHeightMap(*k.grid, k.plane, k.layout);
    k.kernel = std::make_unique<DropKernel>(makeDropKernel(ball, k.voxel, 4));
    k.map = std::make_unique<DropMap>(k.top, *k.kernel);
    // ~1M points: rows 0.2 mm apart, points 0.05 mm apart over the 100 mm square.
    for (double y = 0; y <= 100 + 1e-9; y += 0.2)
      for (double x = 0; x <= 100 + 1e-9; x += 0.05) k.pts.emplace_back(x, y, 0);
    return k;
  }();
  return c;
}

// FNV-1a of n bytes as 16 hex digits: output that should not change shows in a bench's note.
std::string fnv1a(const void* data, size_t n, uint64_t h = 1469598103934665603ull) {
  const unsigned char* p = static_cast<const unsigned char*>(data);
  for (size_t k = 0; k < n; ++k) h = (h ^ p[k]) * 1099511628211ull;
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return hex;
}

bench::BenchResult skipNoDevice() {
  bench::BenchResult r;
  r.skipped = true;
  r.note = "no CUDA device";
  return r;
}

// The steps of the instrumented CUDA calls since cudasteps::last() was cleared, summed by name (a
// step seen twice, two casts, adds up), in the order first seen.
std::vector<std::pair<std::string, double>> summedSteps() {
  std::vector<std::pair<std::string, double>> out;
  for (const auto& st : cudasteps::last()) {
    auto it =
        std::find_if(out.begin(), out.end(), [&](const auto& e) { return e.first == st.name; });
    if (it == out.end()) it = out.insert(out.end(), {st.name, 0.0});
    it->second += st.ms;
  }
  return out;
}

// A CUDA case: one warm-up call, then `runs` calls with the step timers on (CUDA events, see
// core/cuda_steps.h). seconds = median wall time; metrics = each step's median in ms ("upload",
// "kernel", "download", host steps), plus "host other ms": the median of the wall time no step
// covers (for voxelize: validation, triangle setup and binning, brick folding on the host).
bench::BenchResult steppedCuda(const std::function<void()>& f, int runs) {
  f();
  cudasteps::enabled() = true;
  std::vector<double> wall, other;
  std::map<std::string, std::vector<double>> steps;
  std::vector<std::string> order;
  for (int r = 0; r < runs; ++r) {
    cudasteps::last().clear();
    const auto t0 = std::chrono::steady_clock::now();
    f();
    const double w = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    wall.push_back(w);
    double covered = 0;
    for (const auto& [name, ms] : summedSteps()) {
      if (std::find(order.begin(), order.end(), name) == order.end()) order.push_back(name);
      steps[name].push_back(ms);
      covered += ms;
    }
    other.push_back(w * 1e3 - covered);
  }
  cudasteps::enabled() = false;
  const auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[v.size() / 2];
  };
  bench::BenchResult r;
  r.seconds = median(wall);
  for (const auto& name : order) r.metrics.push_back({name + " ms", median(steps[name])});
  r.metrics.push_back({"host other ms", median(other)});
  return r;
}

std::string card(Backend b) {
  return b == Backend::Cuda ? cudaDeviceName() : "CPU " + std::to_string(cpuThreads()) + " threads";
}

bench::BenchResult voxelizeCase(Backend b, int minBlocks = 2, bool hostSetup = false) {
  if (b == Backend::Cuda && !cudaAvailable()) return skipNoDevice();
  Ctx& c = ctx();
  VoxelizeOptions o;
  o.voxel = c.voxel;
  o.backend = b;
  o.cudaMinBlocks = minBlocks;
  o.cudaHostSetup = hostSetup;
  size_t bricks = 0;
  const auto run = [&] { bricks = voxelize(c.mesh, o).allocatedBricks(); };
  bench::BenchResult r;
  if (b == Backend::Cuda) {
    r = steppedCuda(run, 5);
  } else {
    r.seconds = bench::timeMedian(run, 3);
  }
  r.metrics.insert(
      r.metrics.begin(),
      {{"triangles", double(c.mesh.size())}, {"voxel mm", c.voxel}, {"bricks", double(bricks)}});
  r.note = card(b);
  return r;
}

bench::BenchResult raycastCase(Backend b) {
  if (b == Backend::Cuda && !cudaAvailable()) return skipNoDevice();
  Ctx& c = ctx();
  RaycastOptions ro;
  ro.backend = b;
  const auto run = [&] { castHeightMap(*c.grid, c.plane, c.layout, ro); };
  bench::BenchResult r;
  if (b == Backend::Cuda) {
    r = steppedCuda(run, 7);
  } else {
    r.seconds = bench::timeMedian(run, 5);
  }
  r.metrics.insert(r.metrics.begin(), {{"rays", double(c.layout.z.size())},
                                       {"rays/s", c.layout.z.size() / r.seconds}});
  r.note = card(b);
  return r;
}

// The cast alone with the model already in GPU memory (the paper's setting; DeviceSdfGrid).
bench::BenchResult raycastResidentCase() {
  if (!cudaAvailable()) return skipNoDevice();
  Ctx& c = ctx();
  const DeviceSdfGrid d(*c.grid);
  bench::BenchResult r = steppedCuda([&] { d.cast(c.plane, c.layout); }, 15);
  r.metrics.insert(r.metrics.begin(), {{"rays", double(c.layout.z.size())},
                                       {"rays/s", c.layout.z.size() / r.seconds}});
  r.note = card(Backend::Cuda) + ", grid resident";
  return r;
}

// castHeightMap on CUDA of the grid the CUDA voxelizer made, as the whole plan casts it: the grid's
// bytes are still on the device (SdfGrid::deviceCopy), so the call uploads nothing.
bench::BenchResult raycastVoxelizedOnDeviceCase() {
  if (!cudaAvailable()) return skipNoDevice();
  Ctx& c = ctx();
  VoxelizeOptions o;
  o.voxel = c.voxel;
  o.backend = Backend::Cuda;
  const SdfGrid g = voxelize(c.mesh, o);
  RaycastOptions ro;
  ro.backend = Backend::Cuda;
  HeightMap top;
  bench::BenchResult r = steppedCuda([&] { top = castHeightMap(g, c.plane, c.layout, ro); }, 15);
  // The same heights as the cast of the host's grid (the voxelizers agree byte for byte).
  size_t differ = 0;
  for (size_t k = 0; k < top.z.size(); ++k)
    differ += !(top.z[k] == c.top.z[k] || (std::isnan(top.z[k]) && std::isnan(c.top.z[k])));
  r.metrics.insert(r.metrics.begin(), {{"rays", double(c.layout.z.size())},
                                       {"rays/s", c.layout.z.size() / r.seconds},
                                       {"heights unlike the CPU cast", double(differ)}});
  r.note = card(Backend::Cuda) + ", grid from the CUDA voxelizer";
  return r;
}

bench::BenchResult gougeCase(Backend b) {
  if (b == Backend::Cuda && !cudaAvailable()) return skipNoDevice();
  Ctx& c = ctx();
  DropRequest req;
  req.part = c.map.get();
  req.floorZ = 0;
  std::vector<Vec3d> pts;
  bench::BenchResult r;
  if (b == Backend::Cuda) {
    // The points are overwritten by a drop; dropping dropped points again is the same work (the
    // lattice indices of lattice points are the same), so no copy sits in the timed region.
    pts = c.pts;
    r = steppedCuda([&] { dropPoints(req, pts, b); }, 7);
  } else {
    // The input copy (24 MB) is not part of the step: time dropPoints alone, median of 3.
    std::vector<double> t;
    for (int rep = 0; rep < 3; ++rep) {
      pts = c.pts;
      t.push_back(bench::timeMedian([&] { dropPoints(req, pts, b); }, 1));
    }
    std::sort(t.begin(), t.end());
    r.seconds = t[1];
  }
  r.metrics.insert(r.metrics.begin(),
                   {{"CL points", double(pts.size())},
                    {"stencil cells", double(c.kernel->h.size()) / (c.kernel->sub * c.kernel->sub)},
                    {"points/s", pts.size() / r.seconds}});
  r.note = card(b);
  return r;
}

// deviceSteps: the CUDA calls' own steps inside the plan as well (cudasteps, each "cuda … ms",
// summed over calls of the same name); their events perturb the timing a little, so the
// headline case runs without them.
bench::BenchResult wholeCase(Backend b, bool deviceSteps = false) {
  if (b == Backend::Cuda && !cudaAvailable()) return skipNoDevice();
  Ctx& c = ctx();
  PlanOptions o;
  o.voxel = c.voxel;
  o.finishTool = "ball:6";
  o.stepover = 0.2;
  o.backend = b;
  PlanResult res;
  size_t bytes = 0;
  std::string program;
  bench::BenchResult r;
  double postS = 0;
  cudasteps::enabled() = deviceSteps;
  cudasteps::last().clear();
  r.seconds = bench::timeMedian(
      [&] {
        res = planMesh(c.mesh, o);
        const auto tp = std::chrono::steady_clock::now();
        program = gcode::programText(res.toolpath, gcode::PostOptions{});
        bytes = program.size();
        postS = std::chrono::duration<double>(std::chrono::steady_clock::now() - tp).count();
      },
      1);
  const auto& s = res.stats;
  // finish s includes mesh drop s (sharp cells, exact drops on the triangles).
  r.metrics = {{"voxelize s", s.voxelizeS},
               {"raycast s", s.raycastS},
               {"finish s", s.finishS},
               {"mesh drop s", s.meshDropS},
               {"in mesh drop calls s", s.meshInDropS},
               {"mesh checked", double(s.meshChecked)},
               {"link s", s.linkS},
               {"G-code text s", postS},
               {"CL points", double(s.finishPoints)},
               {"G-code bytes", double(bytes)}};
  // Every step of the plan (PlanStats::steps), for the breakdown.
  for (const auto& [name, sec] : s.steps) r.metrics.push_back({"step " + name + " s", sec});
  if (deviceSteps) {
    cudasteps::enabled() = false;
    for (const auto& [name, ms] : summedSteps()) r.metrics.push_back({"cuda " + name + " ms", ms});
  }
  r.note = card(b) + ", G-code hash " + fnv1a(program.data(), program.size());
  return r;
}

}  // namespace

VOXCAM_BENCH("plan/voxelize cpu") { return voxelizeCase(Backend::Cpu); }
VOXCAM_BENCH("plan/voxelize cuda") { return voxelizeCase(Backend::Cuda); }
// The same with the narrow-band kernel built for 1 block per SM (94 registers, no spills; the
// default is 2, voxelize_cuda.cu).
VOXCAM_BENCH("plan/voxelize cuda 1 block/SM") { return voxelizeCase(Backend::Cuda, 1); }
// The same with the triangle setup and binning on the host (prepare) instead of the device.
VOXCAM_BENCH("plan/voxelize cuda host setup") { return voxelizeCase(Backend::Cuda, 2, true); }
VOXCAM_BENCH("plan/raycast cpu") { return raycastCase(Backend::Cpu); }
VOXCAM_BENCH("plan/raycast cuda") { return raycastCase(Backend::Cuda); }
VOXCAM_BENCH("plan/raycast cuda resident") { return raycastResidentCase(); }
VOXCAM_BENCH("plan/raycast cuda voxelized on cuda") { return raycastVoxelizedOnDeviceCase(); }
VOXCAM_BENCH("plan/gouge-free cpu") { return gougeCase(Backend::Cpu); }
VOXCAM_BENCH("plan/gouge-free cuda") { return gougeCase(Backend::Cuda); }
// The mesh structures the whole plan builds on the 1M-triangle part: MeshDrop's plan-view buckets
// (ball 6) and the sharp-cell re-cast of the part height map on the mesh (its own buckets and the
// vertical hits), each timed alone (median of 3).
VOXCAM_BENCH("plan/mesh buckets") {
  Ctx& c = ctx();
  bench::BenchResult r;
  const Cutter ball = Cutter::ball(6);
  const double dropS = bench::timeMedian([&] { MeshDrop d(c.mesh, ball); }, 3);
  const double hitsS = bench::timeMedian(
      [&] {
        HeightMap t = c.top;
        refineHeightsOnMesh(t, c.mesh, c.plane.p0.z() + 1.0, Backend::Cpu);
      },
      3);
  r.seconds = dropS + hitsS;
  r.metrics = {{"MeshDrop build s", dropS}, {"mesh re-cast s", hitsS},
               {"triangles", double(c.mesh.size())}};
  r.note = std::to_string(cpuThreads()) + " threads";
  return r;
}
// liftOnMesh alone (ball 6, the whole plan's sharpTol 0.005 and chordTol 0.001) on the raster of
// gouge-free cpu dropped by rows: MeshDrop, the sharp cells and the passes built once untimed, the
// lift timed on a fresh copy of the passes (median of 3). About the points the whole plan checks.
// On CUDA the tables' upload (prepareDevice) is untimed too; the hashes of the two cases agree
// when the backends give the same bits.
bench::BenchResult meshDropCase(Backend b) {
  if (b == Backend::Cuda && !cudaAvailable()) return skipNoDevice();
  Ctx& c = ctx();
  const Cutter ball = Cutter::ball(6);
  MeshDrop drop(c.mesh, ball);
  if (b == Backend::Cuda) drop.prepareDevice();
  const std::vector<uint8_t> sharp = sharpCells(c.top, 0.005, ball.radius());
  DropRequest req;
  req.part = c.map.get();
  req.floorZ = 0;
  std::vector<Vec3d> pts = c.pts;
  dropPoints(req, pts, Backend::Cpu);
  std::vector<std::vector<Vec3d>> rows;
  for (size_t k = 0; k < pts.size(); ++k) {
    if (k == 0 || pts[k].y() != pts[k - 1].y()) rows.emplace_back();
    rows.back().push_back(pts[k]);
  }
  MeshLiftStats st;
  std::vector<double> t;
  std::vector<std::vector<Vec3d>> passes;
  for (int rep = 0; rep < 3; ++rep) {
    passes = rows;
    t.push_back(
        bench::timeMedian([&] { st = liftOnMesh(drop, c.top, sharp, passes, 0.001, b); }, 1));
  }
  std::sort(t.begin(), t.end());
  // The lifted passes' bits, hashed into the note: a change in any point shows.
  std::vector<double> bits;
  for (const auto& p : passes)
    for (const Vec3d& q : p) bits.insert(bits.end(), {q.x(), q.y(), q.z()});
  bench::BenchResult r;
  r.seconds = t[1];
  r.metrics = {{"mesh checked", double(st.checked)}, {"lifted", double(st.lifted)},
               {"inserted", double(st.inserted)},    {"max lift mm", st.maxLift},
               {"drop calls", double(st.dropCalls)}, {"in drop calls s", st.dropS}};
  for (const auto& [name, sec] : st.steps) r.metrics.push_back({"step " + name + " s", sec});
  r.note = card(b) + ", passes hash " + fnv1a(bits.data(), bits.size() * sizeof(double));
  return r;
}
// The plan's host stencils over the part's top map (1M cells), each timed alone (median of 5):
// the sharp cells of the exact mesh drop, the wall guard, a drop map and the grown silhouette.
// Their outputs' bits are hashed into the note, so a faster stencil shows any change it makes.
VOXCAM_BENCH("plan/host stencils") {
  Ctx& c = ctx();
  const Cutter ball = Cutter::ball(6);
  std::vector<uint8_t> sharp;
  HeightMap safe;
  std::unique_ptr<DropMap> dm;
  Region region;
  bench::BenchResult r;
  DropKernel kernel;
  const double tKernel = bench::timeMedian([&] { kernel = makeDropKernel(ball, c.voxel, 4); });
  const double tSharp = bench::timeMedian([&] { sharp = sharpCells(c.top, 0.005, ball.radius()); });
  const double tGuard = bench::timeMedian([&] { safe = guardSteepJumps(c.top, 2 * c.voxel); });
  const double tMap = bench::timeMedian([&] { dm = std::make_unique<DropMap>(safe, *c.kernel); });
  const double tRegion =
      bench::timeMedian([&] { region = silhouetteRegion(c.top, ball.radius()); });
  r.seconds = tKernel + tSharp + tGuard + tMap + tRegion;
  r.metrics = {{"drop kernel ms", tKernel * 1e3},
               {"sharp cells ms", tSharp * 1e3},
               {"wall guard ms", tGuard * 1e3},
               {"drop map ms", tMap * 1e3},
               {"region ms", tRegion * 1e3},
               {"sharp", double(std::count(sharp.begin(), sharp.end(), uint8_t(1)))}};
  std::vector<int> rows;
  for (const auto& q : kernel.rows) rows.insert(rows.end(), {q.dj, q.i0, q.n, q.off});
  rows.insert(rows.end(), kernel.setStart.begin(), kernel.setStart.end());
  r.note = "CPU " + std::to_string(cpuThreads()) + " threads, hashes: kernel " +
           fnv1a(kernel.h.data(), kernel.h.size() * sizeof(float)) + "/" +
           fnv1a(rows.data(), rows.size() * sizeof(int)) + ", sharp " +
           fnv1a(sharp.data(), sharp.size()) + ", guard " +
           fnv1a(safe.z.data(), safe.z.size() * sizeof(float)) + ", map " +
           fnv1a(dm->padded().data(), dm->padded().size() * sizeof(float)) + ", region " +
           fnv1a(region.inside.data(), region.inside.size());
  return r;
}

// The exact drop per point, ball 6 against bull 6:1 (the corner radius of issue 23), on the 1M-
// triangle part: every 5th raster point (~200k), unbounded and bounded below by the same
// cutter's height-map drop (what liftOnMesh passes). The MeshDrops, drop maps and bounds are
// built untimed; each dropMany is the median of 3. The drops' bits are hashed into the note.
bench::BenchResult meshDropPerPointCase(Backend b) {
  if (b == Backend::Cuda && !cudaAvailable()) return skipNoDevice();
  Ctx& c = ctx();
  std::vector<double> xy;
  for (size_t k = 0; k < c.pts.size(); k += 5) xy.insert(xy.end(), {c.pts[k].x(), c.pts[k].y()});
  const size_t n = xy.size() / 2;
  bench::BenchResult r;
  r.metrics.push_back({"points", double(n)});
  double us[2][2] = {};
  std::string hashes;
  int t = 0;
  for (const char* tool : {"ball:6", "bull:6:1"}) {
    const Cutter cut = Cutter::parse(tool);
    MeshDrop drop(c.mesh, cut);
    if (b == Backend::Cuda) drop.prepareDevice();
    const DropKernel kernel = makeDropKernel(cut, c.voxel, 4);
    const DropMap map(c.top, kernel);
    DropRequest req;
    req.part = &map;
    req.floorZ = 0;
    std::vector<Vec3d> pts(n);
    for (size_t k = 0; k < n; ++k) pts[k] = Vec3d(xy[2 * k], xy[2 * k + 1], 0);
    dropPoints(req, pts, Backend::Cpu);
    std::vector<double> lo(n), z(n), zFree(n);
    for (size_t k = 0; k < n; ++k) lo[k] = pts[k].z();
    const double tFree =
        bench::timeMedian([&] { drop.dropMany(xy.data(), nullptr, n, zFree.data(), b); }, 3);
    const double tBound =
        bench::timeMedian([&] { drop.dropMany(xy.data(), lo.data(), n, z.data(), b); }, 3);
    size_t lifted = 0;
    double maxLift = 0;
    for (size_t k = 0; k < n; ++k) {
      lifted += z[k] > lo[k] + 1e-6;
      maxLift = std::max(maxLift, z[k] - lo[k]);
    }
    us[t][0] = tFree / double(n) * 1e6, us[t][1] = tBound / double(n) * 1e6;
    const std::string name(tool);
    r.metrics.push_back({name + " unbounded us/point", us[t][0]});
    r.metrics.push_back({name + " bounded us/point", us[t][1]});
    r.metrics.push_back({name + " lifted above the map", double(lifted)});
    r.metrics.push_back({name + " max lift mm", maxLift});
    hashes += " " + name + " " + fnv1a(zFree.data(), n * sizeof(double)) + "/" +
              fnv1a(z.data(), n * sizeof(double));
    r.seconds += tFree + tBound;
    ++t;
  }
  r.metrics.push_back({"bull/ball unbounded", us[1][0] / us[0][0]});
  r.metrics.push_back({"bull/ball bounded", us[1][1] / us[0][1]});
  r.note = card(b) + ", drops hash" + hashes;
  return r;
}

// Issue 23's bull plan: the whole plan with bull:6:1 at stepover 0.8 on the 1M-triangle part,
// without and with the exact mesh drop, and the ball 6 plan with it for comparison; every
// finishing feed point is then checked against the exact drop there (MeshDrop::dropMany,
// unbounded): the worst gouge, and how many points are more than 1 µm into the part (points
// not re-dropped keep the height map's bound: kinks below sharpTol, 5 µm). seconds = the bull
// plan with the mesh drop.
bench::BenchResult wholeBullCase(Backend b) {
  if (b == Backend::Cuda && !cudaAvailable()) return skipNoDevice();
  Ctx& c = ctx();
  bench::BenchResult r;
  for (const int variant : {0, 1, 2}) {
    const bool mesh = variant > 0;
    const char* tool = variant == 2 ? "ball:6" : "bull:6:1";
    const MeshDrop exact(c.mesh, Cutter::parse(tool));
    PlanOptions o;
    o.voxel = c.voxel;
    o.finishTool = tool;
    o.stepover = 0.8;
    o.backend = b;
    o.meshDrop = mesh;
    PlanResult res;
    const double s = bench::timeMedian([&] { res = planMesh(c.mesh, o); }, 1);
    std::vector<double> xy, zs;
    for (const auto& p : res.toolpath.operations.back().points) {
      if (p.kind == gcode::PointKind::Rapid) continue;
      xy.insert(xy.end(), {p.p.x(), p.p.y()});
      zs.push_back(p.p.z());
    }
    std::vector<double> z(zs.size());
    exact.dropMany(xy.data(), nullptr, zs.size(), z.data(), b);
    double gouge = -kInf;
    size_t over = 0;
    for (size_t k = 0; k < zs.size(); ++k) {
      gouge = std::max(gouge, z[k] - zs[k]);
      over += z[k] - zs[k] > 1e-3;
    }
    const std::string tag = variant == 2 ? "ball:6 with mesh drop"
                            : mesh       ? "with mesh drop"
                                         : "without";
    r.metrics.push_back({tag + ": plan s", s});
    r.metrics.push_back({tag + ": worst gouge um", gouge * 1e3});
    r.metrics.push_back({tag + ": feed points > 1 um in", double(over)});
    if (variant == 1) {
      r.seconds = s;
      r.metrics.push_back({"feed points", double(zs.size())});
      r.metrics.push_back({"mesh checked", double(res.stats.meshChecked)});
      r.metrics.push_back({"mesh lifted", double(res.stats.meshLifted)});
      r.metrics.push_back({"mesh inserted", double(res.stats.meshInserted)});
      r.metrics.push_back({"mesh drop s", res.stats.meshDropS});
      r.metrics.push_back({"in mesh drop calls s", res.stats.meshInDropS});
    }
  }
  r.note = card(b);
  return r;
}

VOXCAM_BENCH("plan/mesh drop per point cpu") { return meshDropPerPointCase(Backend::Cpu); }
VOXCAM_BENCH("plan/mesh drop per point cuda") { return meshDropPerPointCase(Backend::Cuda); }
VOXCAM_BENCH("plan/whole bull cpu") { return wholeBullCase(Backend::Cpu); }
VOXCAM_BENCH("plan/whole bull cuda") { return wholeBullCase(Backend::Cuda); }
VOXCAM_BENCH("plan/mesh drop cpu") { return meshDropCase(Backend::Cpu); }
VOXCAM_BENCH("plan/mesh drop cuda") { return meshDropCase(Backend::Cuda); }
VOXCAM_BENCH("plan/whole cpu") { return wholeCase(Backend::Cpu); }
VOXCAM_BENCH("plan/whole cuda") { return wholeCase(Backend::Cuda); }
VOXCAM_BENCH("plan/whole cuda steps") { return wholeCase(Backend::Cuda, true); }
