#pragma once
// `voxcam sweep status DIR`: every variant's state from its files, the queue (squeue, sacct) of
// the Slurm submissions that ran it, and for the local engine its live temporary folder.
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tools/sweep/sweep_dir.h"
#include "tools/sweep/sweep_spec.h"

namespace voxcam::sweep {

struct VariantStatus {
  size_t variant = 0;
  // pass | fail (finished, by verdict) | failed (the task exited non-zero) | missing (no result,
  // not queued: killed, cancelled, never run) | pending | running
  std::string state;
  std::string detail;  // the queue's state and reason, or the last stderr line
};

struct SweepStatus {
  std::string engine;  // the last engine used ("" before any run)
  std::vector<VariantStatus> variants;
  std::map<std::string, size_t> counts;           // state → variants
  std::vector<std::string> activeJobs;            // Slurm jobs still pending or running
  nlohmann::json jobs = nlohmann::json::array();  // per job: id, role, states
};

// Never queries Slurm when the sweep has not been submitted to it.
SweepStatus sweepStatus(const SweepDir& d, const Sweep& s);
nlohmann::json statusJson(const SweepStatus& st);
std::string statusText(const SweepStatus& st, const Sweep& s);
// The variants to run again: failed and missing ones (not those still queued or running).
std::vector<size_t> variantsToResume(const SweepStatus& st);

}  // namespace voxcam::sweep
