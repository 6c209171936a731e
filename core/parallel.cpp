#include "core/parallel.h"

#include <atomic>
#include <cstdio>
#include <mutex>
#include <thread>

#include "core/errors.h"
#include "core/progress.h"
#ifdef VOXCAM_HAVE_CUDA
#include "core/parallel_cuda.h"
#endif
#ifdef VOXCAM_HAVE_OPENMP
#include <omp.h>
#endif

namespace voxcam {

namespace {

// The device count is queried once: cudaGetDeviceCount initialises the driver (tens of ms).
int deviceCount() {
#ifdef VOXCAM_HAVE_CUDA
  static const int n = detail::cudaDeviceCountOrZero();
  return n;
#else
  return 0;
#endif
}

std::once_flag gNoticeOnce;

}  // namespace

Backend parseBackend(const std::string& s) {
  if (s == "auto") return Backend::Auto;
  if (s == "cpu") return Backend::Cpu;
  if (s == "cuda") return Backend::Cuda;
  throw UsageError("unknown backend '" + s + "', expected auto, cpu or cuda", "--backend");
}

const char* backendName(Backend b) {
  switch (b) {
    case Backend::Auto: return "auto";
    case Backend::Cpu: return "cpu";
    case Backend::Cuda: return "cuda";
  }
  return "?";
}

bool cudaBuilt() {
#ifdef VOXCAM_HAVE_CUDA
  return true;
#else
  return false;
#endif
}

bool cudaAvailable() { return deviceCount() > 0; }

int cudaDeviceCount() { return deviceCount(); }

std::string cudaDeviceName() {
#ifdef VOXCAM_HAVE_CUDA
  if (cudaAvailable()) return detail::cudaDeviceNameOf(0);
#endif
  return {};
}

Backend resolveBackend(Backend requested) {
  switch (requested) {
    case Backend::Cpu: return Backend::Cpu;
    case Backend::Cuda:
      if (!cudaBuilt())
        throw UsageError("this voxcam was built without CUDA", "--backend cuda");
      if (!cudaAvailable()) throw UsageError("no CUDA device found", "--backend cuda");
      return Backend::Cuda;
    case Backend::Auto:
      if (cudaAvailable()) return Backend::Cuda;
      if (cudaBuilt()) {
        std::call_once(gNoticeOnce, [] {
          if (progressMode() != ProgressMode::Quiet)
            std::fputs("voxcam: CUDA built but no GPU found; using the CPU\n", stderr);
        });
      }
      return Backend::Cpu;
  }
  return Backend::Cpu;
}

int cpuThreads() {
#ifdef VOXCAM_HAVE_OPENMP
  return omp_get_max_threads();
#else
  const unsigned n = std::thread::hardware_concurrency();
  return n == 0 ? 1 : int(n);
#endif
}

}  // namespace voxcam
