#pragma once
// Execution backend selection. Small work stays sequential (manifold's policy by size); large
// work runs on OpenMP threads or, where built and present, on the GPU.
#include <algorithm>
#include <cstdint>
#include <string>

namespace voxcam {

enum class Backend { Auto, Cpu, Cuda };

Backend parseBackend(const std::string& s);  // "auto" | "cpu" | "cuda"; throws UsageError
const char* backendName(Backend b);
bool cudaBuilt();        // compiled with CUDA kernels
bool cudaAvailable();    // built and a device is present (checked once)
int cudaDeviceCount();   // devices this process sees (0 when not built or none; checked once)
std::string cudaDeviceName();
// Resolves Auto: Cuda when available, else Cpu (printing a one-line notice once if CUDA was
// built but no device was found). A forced Cuda without a device throws UsageError.
Backend resolveBackend(Backend requested);
int cpuThreads();

// parallelFor(n, f): f(i) for i in [0, n), on OpenMP threads when n ≥ grain. Scheduled in
// chunks of up to 64 indices, fewer where n is small for the thread count (at least ~8 chunks a
// thread): a loop over the ~1000 rows of a height map made 17 chunks of 64 for 16 threads, so
// one thread ran two and the loop took twice its share.
template <typename F>
void parallelFor(int64_t n, F&& f, int64_t grain = 1024) {
  if (n < grain) {
    for (int64_t i = 0; i < n; ++i) f(i);
    return;
  }
  const int64_t chunk = std::clamp<int64_t>(n / (8 * int64_t(cpuThreads())), 1, 64);
#pragma omp parallel for schedule(dynamic, chunk)
  for (int64_t i = 0; i < n; ++i) f(i);
}

}  // namespace voxcam
