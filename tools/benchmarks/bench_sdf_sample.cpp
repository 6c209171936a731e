// sampleBatch on CPU (OpenMP) and CUDA: trilinear samples per second and the GPU/CPU ratio.
#include <random>

#include "core/parallel.h"
#include "core/sdf_sample.h"
#include "tools/benchmarks/bench.h"

namespace {

using voxcam::Backend;
using voxcam::Vec3d;

struct SphereSetup {
  voxcam::SdfGrid grid;
  std::vector<Vec3d> points;
};

// A 20 mm sphere at 0.1 mm voxels (400³ grid) and 4M points in its box, a third near the surface.
const SphereSetup& setup() {
  static const SphereSetup s = [] {
    SphereSetup r;
    voxcam::Aabb box;
    box.extend(Vec3d(-10, -10, -10));
    box.extend(Vec3d(10, 10, 10));
    const auto spec = voxcam::GridSpec::covering(box, 0.1, 0.5);
    r.grid = voxcam::SdfGrid::fromSdf(spec, [](const Vec3d& p) { return p.norm() - 9.0; });
    std::mt19937_64 rng(42);
    std::uniform_real_distribution<double> u(-10, 10);
    r.points.resize(size_t(4) << 20);
    for (auto& p : r.points) {
      p = Vec3d(u(rng), u(rng), u(rng));
      if ((&p - r.points.data()) % 3 == 0) p = p.normalized() * (9.0 + 0.05 * u(rng));
    }
    return r;
  }();
  return s;
}

double samplesPerSecond(Backend b, double* seconds) {
  const auto& s = setup();
  *seconds = voxcam::bench::timeMedian([&] { (void)voxcam::sampleBatch(s.grid, s.points, b); }, 5);
  return double(s.points.size()) / *seconds;
}

}  // namespace

VOXCAM_BENCH("sdf_sample/cpu 4M points") {
  voxcam::bench::BenchResult r;
  const double rate = samplesPerSecond(Backend::Cpu, &r.seconds);
  r.metrics = {{"samples/s", rate}, {"threads", double(voxcam::cpuThreads())}};
  r.note = "sphere R9 at 0.1 mm, a third of the points near the surface";
  return r;
}

VOXCAM_BENCH("sdf_sample/cuda vs cpu 4M points") {
  voxcam::bench::BenchResult r;
  if (!voxcam::cudaAvailable()) {
    r.skipped = true;
    r.note = voxcam::cudaBuilt() ? "no CUDA device" : "built without CUDA";
    return r;
  }
  double cpuSeconds = 0;
  const double cpuRate = samplesPerSecond(Backend::Cpu, &cpuSeconds);
  (void)voxcam::sampleBatch(setup().grid, setup().points, Backend::Cuda);  // warm-up: context
  const double gpuRate = samplesPerSecond(Backend::Cuda, &r.seconds);
  r.metrics = {{"samples/s", gpuRate}, {"ratio vs cpu", gpuRate / cpuRate}};
  r.note = voxcam::cudaDeviceName() + ", upload+download included";
  return r;
}
