#pragma once
// The Slurm engine: one `sbatch --array` submission whose tasks run `voxcam sweep task DIR K`
// (never one submission per variant), then one collect job that runs after it whatever its
// tasks' fate (--dependency=afterany). Job state: slurm_queue.h and the tasks' own files.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tools/sweep/slurm_queue.h"
#include "tools/sweep/sweep_dir.h"
#include "tools/sweep/sweep_spec.h"

namespace voxcam::sweep {

// "0-5", "1,4-6", with "%P" appended when maxParallel > 0. `variants` sorted ascending.
std::string arraySpec(const std::vector<size_t>& variants, int maxParallel);
// Splits --slurm-opt text into words as a shell would (quotes, backslashes; no expansion).
// Throws UsageError for an unclosed quote.
std::vector<std::string> splitWords(const std::string& text);

struct SlurmSubmit {
  std::string exe;                      // voxcam, as the compute nodes see it
  std::vector<std::string> globalArgs;  // before "sweep task" (e.g. --backend cpu)
  std::vector<std::string> extra;       // --slurm-opt words, after the sweep file's options
};

// sbatch's arguments for the array and for the collect job (without "sbatch").
std::vector<std::string> arrayArgs(const Sweep& s, const SweepDir& d, const std::string& spec,
                                   const std::vector<std::string>& extra);
std::vector<std::string> collectArgs(const Sweep& s, const SweepDir& d,
                                     const std::string& arrayJob);

struct Submission {
  std::string arrayJob, collectJob;
  std::vector<size_t> variants;
};
// Writes the task and collect scripts, submits both and records them in engine.json. Throws
// UsageError when sbatch is not on PATH or refuses (its message included; nothing is left
// queued).
Submission submitSlurm(const Sweep& s, const SweepDir& d, const std::vector<size_t>& variants,
                       const SlurmSubmit& o);

// engine.json: {"engine": "local" | "slurm", "submissions": [{"array_job", "collect_job",
// "variants", "array"}]}.
nlohmann::json readEngineFile(const SweepDir& d);
void recordEngine(const SweepDir& d, const std::string& engine, const Submission* sub);

}  // namespace voxcam::sweep
