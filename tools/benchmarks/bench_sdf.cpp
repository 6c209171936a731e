// SdfGrid: build time and memory per surface area of a sphere from its analytic SDF, and the rate
// of trilinear samples and ray casts on the CPU (one thread and all threads).
#include <time.h>

#include <cmath>
#include <random>
#include <string>

#include "core/parallel.h"
#include "core/sdf_grid.h"
#include "tools/benchmarks/bench.h"

namespace {

using voxcam::Vec3d;

constexpr double kRadius = 20.0;  // mm

voxcam::GridSpec sphereSpec(double voxel) {
  voxcam::Aabb box;
  box.extend(Vec3d::Constant(-kRadius));
  box.extend(Vec3d::Constant(kRadius));
  return voxcam::GridSpec::covering(box, voxel, 4 * voxel);
}

// Off the lattice, so that no symmetry flatters the counts.
const Vec3d kCentre(0.0123, -0.0071, 0.0042);
double sphereSdf(const Vec3d& p) { return (p - kCentre).norm() - kRadius; }

voxcam::bench::BenchResult buildCase(double voxel) {
  voxcam::bench::BenchResult r;
  const auto spec = sphereSpec(voxel);
  voxcam::SdfGrid g;
  r.seconds = voxcam::bench::timeMedian([&] { g = voxcam::SdfGrid::fromSdf(spec, sphereSdf); }, 3);
  const double area = 4 * voxcam::kPi * kRadius * kRadius;
  const double dense = double(spec.dims.x()) * spec.dims.y() * spec.dims.z();
  r.metrics = {{"bytes/mm2", double(g.memoryBytes()) / area},
               {"MiB", double(g.memoryBytes()) / (1 << 20)},
               {"bricks", double(g.allocatedBricks())},
               {"vs dense bytes", double(g.memoryBytes()) / dense},
               {"estimate/actual",
                double(voxcam::SdfGrid::estimateBytes(spec, area)) / double(g.memoryBytes())}};
  r.note = "sphere R20 mm, " + std::to_string(spec.dims.x()) + "^3 voxels, " +
           std::to_string(voxcam::cpuThreads()) + " threads";
  return r;
}

struct SampleSetup {
  voxcam::SdfGrid grid;
  std::vector<Vec3d> points;  // in the ramp band |d| < w
  std::vector<Vec3d> rayOrigins, rayDirs;
};

const SampleSetup& sampleSetup() {
  static const SampleSetup s = [] {
    SampleSetup r;
    r.grid = voxcam::SdfGrid::fromSdf(sphereSpec(0.05), sphereSdf);
    const double w = r.grid.spec().rampHalfWidth();
    std::mt19937_64 rng(42);
    std::normal_distribution<double> n;
    std::uniform_real_distribution<double> u(-1, 1);
    auto unit = [&] { return Vec3d(n(rng), n(rng), n(rng)).normalized(); };
    r.points.resize(size_t(1) << 21);
    for (auto& p : r.points) p = kCentre + (kRadius + w * u(rng)) * unit();
    r.rayOrigins.resize(size_t(1) << 14);
    r.rayDirs.resize(r.rayOrigins.size());
    for (size_t i = 0; i < r.rayOrigins.size(); ++i) {
      r.rayOrigins[i] = kCentre + (kRadius + 1.0) * unit();  // 1 mm above the surface
      r.rayDirs[i] = (kCentre + 0.5 * kRadius * unit() - r.rayOrigins[i]).normalized();
    }
    return r;
  }();
  return s;
}

voxcam::bench::BenchResult sampleCase(int threads) {
  const auto& s = sampleSetup();
  const auto view = s.grid.view();
  const int64_t n = int64_t(s.points.size());
  double sink = 0;
  voxcam::bench::BenchResult r;
  r.seconds = voxcam::bench::timeMedian(
      [&] {
        double sum = 0;
#pragma omp parallel for num_threads(threads) reduction(+ : sum) schedule(static)
        for (int64_t i = 0; i < n; ++i) {
          const Vec3d& p = s.points[size_t(i)];
          sum += view.sample(p.x(), p.y(), p.z());
        }
        sink = sum;
      },
      5);
  r.metrics = {{"samples/s", double(n) / r.seconds}, {"threads", double(threads)}};
  if (threads == 1) {
    // CPU time of this thread too: on a shared, loaded machine wall time undercounts the rate.
    timespec a{}, b{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &a);
    double sum = 0;
    for (int64_t i = 0; i < n; ++i) {
      const Vec3d& p = s.points[size_t(i)];
      sum += view.sample(p.x(), p.y(), p.z());
    }
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &b);
    if (sum != sink) r.note = "checksum mismatch! ";
    const double cpu = double(b.tv_sec - a.tv_sec) + 1e-9 * double(b.tv_nsec - a.tv_nsec);
    r.metrics.push_back({"samples/cpu-s", double(n) / cpu});
  }
  r.note += "2M random points in the ramp band of the R20 sphere at 0.05 mm (checksum " +
            std::to_string(int64_t(sink) % 1000) + ")";
  return r;
}

voxcam::bench::BenchResult raycastCase(int threads) {
  const auto& s = sampleSetup();
  const int64_t n = int64_t(s.rayOrigins.size());
  int64_t hits = 0;
  voxcam::bench::BenchResult r;
  r.seconds = voxcam::bench::timeMedian(
      [&] {
        int64_t h = 0;
#pragma omp parallel for num_threads(threads) reduction(+ : h) schedule(static)
        for (int64_t i = 0; i < n; ++i)
          h += s.grid.raycast(s.rayOrigins[size_t(i)], s.rayDirs[size_t(i)], 3 * kRadius)
                   .has_value();
        hits = h;
      },
      3);
  r.metrics = {{"rays/s", double(n) / r.seconds},
               {"threads", double(threads)},
               {"hit share", double(hits) / double(n)}};
  r.note = "16k rays from 1 mm above the surface (20 voxels of march), tol 1e-4 mm";
  return r;
}

}  // namespace

VOXCAM_BENCH("sdf_grid/build sphere R20 0.05mm") { return buildCase(0.05); }
VOXCAM_BENCH("sdf_grid/build sphere R20 0.1mm") { return buildCase(0.1); }
VOXCAM_BENCH("sdf_grid/trilinear 1 thread") { return sampleCase(1); }
VOXCAM_BENCH("sdf_grid/trilinear all threads") { return sampleCase(voxcam::cpuThreads()); }
VOXCAM_BENCH("sdf_grid/raycast 1 thread") { return raycastCase(1); }
VOXCAM_BENCH("sdf_grid/raycast all threads") { return raycastCase(voxcam::cpuThreads()); }
