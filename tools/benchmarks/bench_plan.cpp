// Planner benchmarks (issue 4): a 100 × 100 × 50 mm freeform part from a generated ~1M-triangle
// height-field mesh at 0.1 mm voxels, a finishing raster of ~1M CL points with a 6 mm ball.
// Steps: voxelize, ray cast the part height map, gouge-free update, whole plan to G-code text; CPU
// (OpenMP) and CUDA when a device exists. VOXCAM_BENCH_PLAN_VOXEL and VOXCAM_BENCH_PLAN_CELLS
// (top-grid cells per side, 500 → 1M triangles) scale it down on small machines.
#include <algorithm>
#include <cstdlib>
#include <memory>
#include <sstream>

#include "core/parallel.h"
#include "core/voxelize.h"
#include "gcode/post.h"
#include "planner/gouge_free.h"
#include "planner/machining_plane.h"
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
  return 25 + 12 * std::sin(x / 11) * std::cos(y / 8) + 6 * std::exp(-((x - 60) * (x - 60) + (y - 40) * (y - 40)) / 300) +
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

bench::BenchResult skipNoDevice() {
  bench::BenchResult r;
  r.skipped = true;
  r.note = "no CUDA device";
  return r;
}

std::string card(Backend b) { return b == Backend::Cuda ? cudaDeviceName() : "CPU " + std::to_string(cpuThreads()) + " threads"; }

bench::BenchResult voxelizeCase(Backend b) {
  if (b == Backend::Cuda && !cudaAvailable()) return skipNoDevice();
  Ctx& c = ctx();
  VoxelizeOptions o;
  o.voxel = c.voxel;
  o.backend = b;
  size_t bricks = 0;
  bench::BenchResult r;
  r.seconds = bench::timeMedian([&] { bricks = voxelize(c.mesh, o).allocatedBricks(); }, 3);
  r.metrics = {{"triangles", double(c.mesh.size())}, {"voxel mm", c.voxel}, {"bricks", double(bricks)}};
  r.note = card(b);
  return r;
}

bench::BenchResult raycastCase(Backend b) {
  if (b == Backend::Cuda && !cudaAvailable()) return skipNoDevice();
  Ctx& c = ctx();
  RaycastOptions ro;
  ro.backend = b;
  bench::BenchResult r;
  r.seconds = bench::timeMedian([&] { castHeightMap(*c.grid, c.plane, c.layout, ro); }, 5);
  r.metrics = {{"rays", double(c.layout.z.size())}, {"rays/s", c.layout.z.size() / r.seconds}};
  r.note = card(b);
  return r;
}

// The cast alone with the model already in GPU memory (the paper's setting; DeviceSdfGrid).
bench::BenchResult raycastResidentCase() {
  if (!cudaAvailable()) return skipNoDevice();
  Ctx& c = ctx();
  const DeviceSdfGrid d(*c.grid);
  d.cast(c.plane, c.layout);  // warm-up
  bench::BenchResult r;
  r.seconds = bench::timeMedian([&] { d.cast(c.plane, c.layout); }, 9);
  r.metrics = {{"rays", double(c.layout.z.size())}, {"rays/s", c.layout.z.size() / r.seconds}};
  r.note = card(Backend::Cuda) + ", grid resident";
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
  // The input copy (24 MB) is not part of the step: time dropPoints alone, median of 3.
  std::vector<double> t;
  for (int rep = 0; rep < 3; ++rep) {
    pts = c.pts;
    t.push_back(bench::timeMedian([&] { dropPoints(req, pts, b); }, 1));
  }
  std::sort(t.begin(), t.end());
  r.seconds = t[1];
  r.metrics = {{"CL points", double(pts.size())},
               {"stencil cells", double(c.kernel->h.size()) / (c.kernel->sub * c.kernel->sub)},
               {"points/s", pts.size() / r.seconds}};
  r.note = card(b);
  return r;
}

bench::BenchResult wholeCase(Backend b) {
  if (b == Backend::Cuda && !cudaAvailable()) return skipNoDevice();
  Ctx& c = ctx();
  PlanOptions o;
  o.voxel = c.voxel;
  o.finishTool = "ball:6";
  o.stepover = 0.2;
  o.backend = b;
  PlanResult res;
  size_t bytes = 0;
  bench::BenchResult r;
  r.seconds = bench::timeMedian([&] {
    res = planMesh(c.mesh, o);
    std::ostringstream out;
    gcode::writeProgram(res.toolpath, gcode::PostOptions{}, out);
    bytes = out.str().size();
  }, 1);
  const auto& s = res.stats;
  r.metrics = {{"voxelize s", s.voxelizeS}, {"raycast s", s.raycastS}, {"finish s", s.finishS},
               {"link s", s.linkS}, {"CL points", double(s.finishPoints)}, {"G-code bytes", double(bytes)}};
  r.note = card(b);
  return r;
}

}  // namespace

VOXCAM_BENCH("plan/voxelize cpu") { return voxelizeCase(Backend::Cpu); }
VOXCAM_BENCH("plan/voxelize cuda") { return voxelizeCase(Backend::Cuda); }
VOXCAM_BENCH("plan/raycast cpu") { return raycastCase(Backend::Cpu); }
VOXCAM_BENCH("plan/raycast cuda") { return raycastCase(Backend::Cuda); }
VOXCAM_BENCH("plan/raycast cuda resident") { return raycastResidentCase(); }
VOXCAM_BENCH("plan/gouge-free cpu") { return gougeCase(Backend::Cpu); }
VOXCAM_BENCH("plan/gouge-free cuda") { return gougeCase(Backend::Cuda); }
VOXCAM_BENCH("plan/whole cpu") { return wholeCase(Backend::Cpu); }
VOXCAM_BENCH("plan/whole cuda") { return wholeCase(Backend::Cuda); }
