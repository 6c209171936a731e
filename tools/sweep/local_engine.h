#pragma once
// The local engine: a pool of `voxcam sweep task` worker processes on this machine. Each worker
// slot owns a disjoint share of the cores this process may use (its affinity mask and
// OMP_NUM_THREADS), so workers never oversubscribe them, and at most one GPU
// (CUDA_VISIBLE_DEVICES): with G GPUs the first G slots get one each, the others none.
#include <optional>
#include <string>
#include <vector>

#include "tools/sweep/sweep_dir.h"

namespace voxcam::sweep {

struct WorkerSlot {
  std::vector<int> cpus;
  std::optional<std::string> cudaDevices;  // the CUDA_VISIBLE_DEVICES to set; unset: leave it
};

// Splits `cpus` among the workers: `jobs` of them (0: one per GPU when there are GPUs, else
// one per core), at most one per core; contiguous shares, the remainder to the first slots.
std::vector<WorkerSlot> assignSlots(const std::vector<int>& cpus,
                                    const std::vector<std::string>& gpus, int jobs);
// The CPUs this process may run on (sched_getaffinity).
std::vector<int> allowedCpus();
// The GPUs workers may be given: CUDA_VISIBLE_DEVICES's entries when it is set, else the
// devices CUDA reports ("0", "1", ...).
std::vector<std::string> visibleGpus();

struct LocalOptions {
  std::string exe;                      // the voxcam executable
  std::vector<std::string> globalArgs;  // placed before "sweep task" (e.g. --backend cpu)
  int jobs = 0;                         // 0: assignSlots's default
  bool useGpus = true;                  // false (--backend cpu): no GPU is handed out
  bool quiet = false;
};

struct LocalSummary {
  size_t ran = 0, failed = 0;  // tasks run; those that exited non-zero or were killed
  int workers = 0;
};

// Runs the listed variants, `workers` at a time, with a progress bar; writes logs/K.err and
// logs/K.exit for each. Throws CancelledError after Ctrl-C (the running tasks are interrupted
// and waited for; they leave no result folder).
LocalSummary runLocal(const SweepDir& d, const std::vector<size_t>& variants,
                      const LocalOptions& o);

}  // namespace voxcam::sweep
