#pragma once
// `voxcam sweep task DIR K`: runs variant K of the sweep in DIR, whichever engine launched it.
// The result is built in variants/.K.tmp-HOST-PID and renamed to variants/K only when complete,
// so a task that fails or is killed never leaves a folder that looks finished.
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "tools/scene/scene.h"

namespace voxcam::sweep {

struct TaskOutput {
  nlohmann::json metrics;  // what the variant's metrics.json holds
  std::string program;     // the G-code it verified (inside or outside the output folder)
  std::string report;      // report.html when rendered, else ""
};
// Plans (or takes the program), verifies and reports one scene into outDir; `render` as the sweep
// decides. The CLI passes voxcam's run job (tools/cli/run_job.h); tests pass a fake.
using VariantRunner =
    std::function<TaskOutput(const scene::Scene&, const std::string& outDir, bool render)>;

// Runs variant k. Writes task.json beside the runner's files (engine, host, Slurm ids,
// CUDA_VISIBLE_DEVICES, work seconds) and copies an outside program in. Throws UsageError for
// k out of range, InputError from the sweep or the runner (the temporary is removed).
void runTask(const std::string& dir, long long k, const VariantRunner& run);

}  // namespace voxcam::sweep
