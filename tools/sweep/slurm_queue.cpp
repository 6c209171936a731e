#include "tools/sweep/slurm_queue.h"

#include <algorithm>
#include <chrono>
#include <set>
#include <thread>

#include "core/errors.h"
#include "core/progress.h"
#include "tools/sweep/process.h"

namespace voxcam::sweep {

std::vector<QueueEntry> parseSqueue(const std::string& out) {
  std::vector<QueueEntry> entries;
  size_t i = 0;
  while (i < out.size()) {
    size_t nl = out.find('\n', i);
    if (nl == std::string::npos) nl = out.size();
    const std::string line = out.substr(i, nl - i);
    i = nl + 1;
    std::vector<std::string> f;
    size_t p = 0;
    while (true) {
      const size_t bar = line.find('|', p);
      f.push_back(line.substr(p, bar == std::string::npos ? bar : bar - p));
      if (bar == std::string::npos) break;
      p = bar + 1;
    }
    QueueEntry e;
    if (f.size() >= 3) {  // squeue: %F|%K|%T|%r
      e.job = f[0];
      if (!f[1].empty() && f[1].find_first_not_of("0123456789") == std::string::npos)
        e.arrayTask = std::stol(f[1]);
      e.state = f[2];
      if (f.size() > 3) e.reason = f[3];
    } else if (f.size() == 2) {  // sacct: JobID|State ("12_3", "CANCELLED by 0")
      const size_t us = f[0].find('_');
      e.job = f[0].substr(0, us);
      if (us != std::string::npos) {
        const std::string t = f[0].substr(us + 1);
        if (t.empty() || t.find_first_not_of("0123456789") != std::string::npos) continue;
        e.arrayTask = std::stol(t);
      }
      e.state = f[1].substr(0, f[1].find(' '));
    } else {
      continue;
    }
    if (!e.job.empty() && !e.state.empty()) entries.push_back(e);
  }
  return entries;
}

std::vector<QueueEntry> queryJobs(const std::vector<std::string>& jobs) {
  std::vector<QueueEntry> all;
  if (jobs.empty()) return all;
  auto squeue = [](const std::string& ids) {
    return runProcess({"squeue", "-h", "-r", "-t", "all", "-o", "%F|%K|%T|%r", "-j", ids});
  };
  std::string ids;
  for (const auto& j : jobs) ids += (ids.empty() ? "" : ",") + j;
  ProcessResult r = squeue(ids);
  if (r.code == 0) {
    all = parseSqueue(r.out);
  } else {
    // squeue refuses the whole list when one id is no longer known: ask one by one.
    for (const auto& j : jobs) {
      r = squeue(j);
      if (r.code == 0) {
        auto e = parseSqueue(r.out);
        all.insert(all.end(), e.begin(), e.end());
      }
    }
  }
  std::set<std::string> seen;
  for (const auto& e : all) seen.insert(e.job);
  std::string unknown;
  for (const auto& j : jobs)
    if (!seen.count(j)) unknown += (unknown.empty() ? "" : ",") + j;
  // Jobs squeue has forgotten: sacct, where the cluster keeps accounting.
  if (!unknown.empty() && onPath("sacct")) {
    r = runProcess({"sacct", "-n", "-P", "-X", "-o", "JobID,State", "-j", unknown});
    if (r.code == 0) {
      auto e = parseSqueue(r.out);
      all.insert(all.end(), e.begin(), e.end());
    }
  }
  return all;
}

bool activeState(const std::string& s) {
  static const std::set<std::string> active = {
      "PENDING",   "RUNNING",   "CONFIGURING",  "COMPLETING",  "REQUEUED",
      "RESIZING",  "SUSPENDED", "REQUEUE_HOLD", "REQUEUE_FED", "SIGNALING",
      "STAGE_OUT", "STOPPED",   "RESV_DEL_HOLD"};
  return active.count(s) > 0;
}

void waitForJobs(const std::vector<std::string>& jobs) {
  while (true) {
    const auto entries = queryJobs(jobs);
    if (std::none_of(entries.begin(), entries.end(),
                     [](const QueueEntry& e) { return activeState(e.state); }))
      return;
    for (int i = 0; i < 20; ++i) {
      if (cancelRequested()) throw CancelledError();
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }
}

}  // namespace voxcam::sweep
