#pragma once
// What Slurm says of a sweep's jobs: squeue (-t all keeps finished jobs for MinJobAge), and
// sacct for those squeue has forgotten where the cluster keeps accounting.
#include <string>
#include <vector>

namespace voxcam::sweep {

struct QueueEntry {
  std::string job;      // the array's job id (or the job's own)
  long arrayTask = -1;  // -1: not an array element
  std::string state;    // PENDING, RUNNING, COMPLETED, CANCELLED, FAILED, TIMEOUT, ...
  std::string reason;
};
// Parses `squeue -h -r -t all -o '%F|%K|%T|%r'` (also sacct-like "JobID|State" lines).
std::vector<QueueEntry> parseSqueue(const std::string& out);
// Queries squeue for these jobs; entries Slurm no longer remembers are simply absent.
std::vector<QueueEntry> queryJobs(const std::vector<std::string>& jobs);
bool activeState(const std::string& state);  // pending, running, configuring, completing, ...

// Waits until none of the jobs is pending or running (polling squeue each second).
void waitForJobs(const std::vector<std::string>& jobs);

}  // namespace voxcam::sweep
