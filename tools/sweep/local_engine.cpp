#include "tools/sweep/local_engine.h"

#include <fcntl.h>
#include <sched.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <thread>

#include "core/errors.h"
#include "core/memory.h"
#include "core/parallel.h"
#include "core/progress.h"

extern char** environ;

namespace voxcam::sweep {

std::vector<WorkerSlot> assignSlots(const std::vector<int>& cpus,
                                    const std::vector<std::string>& gpus, int jobs) {
  const int c = std::max<int>(1, int(cpus.size()));
  int j = jobs > 0 ? jobs : (gpus.empty() ? c : int(gpus.size()));
  j = std::clamp(j, 1, c);
  std::vector<WorkerSlot> slots(static_cast<size_t>(j));
  size_t next = 0;
  for (int i = 0; i < j; ++i) {
    const size_t n = size_t(c / j + (i < c % j ? 1 : 0));
    for (size_t q = 0; q < n && next < cpus.size(); ++q)
      slots[size_t(i)].cpus.push_back(cpus[next++]);
    if (!gpus.empty())
      slots[size_t(i)].cudaDevices = size_t(i) < gpus.size() ? gpus[size_t(i)] : "";
  }
  return slots;
}

std::vector<int> allowedCpus() {
  std::vector<int> out;
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0) {
    for (int i = 0; i < CPU_SETSIZE; ++i)
      if (CPU_ISSET(i, &set)) out.push_back(i);
  }
  if (out.empty()) {
    const unsigned n = std::max(1u, std::thread::hardware_concurrency());
    for (unsigned i = 0; i < n; ++i) out.push_back(int(i));
  }
  return out;
}

std::vector<std::string> visibleGpus() {
  std::vector<std::string> out;
  if (const char* v = std::getenv("CUDA_VISIBLE_DEVICES")) {
    std::string s = v;
    size_t i = 0;
    while (i <= s.size()) {
      const size_t c = s.find(',', i);
      std::string e = s.substr(i, c == std::string::npos ? c : c - i);
      e.erase(0, e.find_first_not_of(' '));
      e.erase(e.find_last_not_of(' ') + 1);
      if (!e.empty()) out.push_back(e);
      if (c == std::string::npos) break;
      i = c + 1;
    }
    return out;
  }
  for (int d = 0; d < cudaDeviceCount(); ++d) out.push_back(std::to_string(d));
  return out;
}

namespace {

struct Launch {
  std::vector<std::string> argv, env;
};

// argv and environment of one task, built before fork (the child only calls exec-safe functions).
Launch prepare(const SweepDir& d, size_t k, const WorkerSlot& slot, const LocalOptions& o,
               size_t memoryShare) {
  Launch l;
  l.argv = {o.exe, "--quiet"};
  l.argv.insert(l.argv.end(), o.globalArgs.begin(), o.globalArgs.end());
  l.argv.insert(l.argv.end(), {"--max-memory", std::to_string(memoryShare), "sweep", "task", d.root,
                               std::to_string(k)});
  // The slot's own values replace the parent's (CUDA_VISIBLE_DEVICES only where the slot sets it).
  auto overridden = [&](const std::string& e) {
    return e.rfind("OMP_NUM_THREADS=", 0) == 0 || e.rfind("VOXCAM_SWEEP_ENGINE=", 0) == 0 ||
           (slot.cudaDevices && e.rfind("CUDA_VISIBLE_DEVICES=", 0) == 0);
  };
  for (char** e = environ; *e; ++e)
    if (!overridden(*e)) l.env.emplace_back(*e);
  l.env.push_back("OMP_NUM_THREADS=" + std::to_string(std::max<size_t>(1, slot.cpus.size())));
  l.env.push_back("VOXCAM_SWEEP_ENGINE=local");
  if (slot.cudaDevices) l.env.push_back("CUDA_VISIBLE_DEVICES=" + *slot.cudaDevices);
  return l;
}

pid_t spawn(const Launch& l, const WorkerSlot& slot, const std::string& errLog) {
  std::vector<char*> argv, envp;
  for (const auto& a : l.argv) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  for (const auto& e : l.env) envp.push_back(const_cast<char*>(e.c_str()));
  envp.push_back(nullptr);
  cpu_set_t set;
  CPU_ZERO(&set);
  for (int c : slot.cpus) CPU_SET(c, &set);
  const pid_t pid = fork();
  if (pid == 0) {
    if (!slot.cpus.empty()) sched_setaffinity(0, sizeof set, &set);
    const int err = open(errLog.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int devnull = open("/dev/null", O_RDWR);
    if (devnull >= 0) dup2(devnull, 0), dup2(devnull, 1);
    if (err >= 0) dup2(err, 2);
    execve(argv[0], argv.data(), envp.data());
    _exit(127);
  }
  return pid;
}

void writeExit(const SweepDir& d, size_t k, int status) {
  const std::string text = WIFEXITED(status) ? std::to_string(WEXITSTATUS(status)) + "\n"
                                             : "signal " + std::to_string(WTERMSIG(status)) + "\n";
  try {
    writeTextAtomic(d.exitFile(k), text);
  } catch (const Error&) {
    // The stderr log and the missing result folder still tell; collect reports it as missing.
  }
}

}  // namespace

LocalSummary runLocal(const SweepDir& d, const std::vector<size_t>& variants,
                      const LocalOptions& o) {
  LocalSummary sum;
  if (variants.empty()) return sum;
  const std::vector<int> cpus = allowedCpus();
  const std::vector<std::string> gpus = o.useGpus ? visibleGpus() : std::vector<std::string>{};
  if (o.jobs > int(cpus.size()) && !o.quiet)
    std::fprintf(stderr,
                 "voxcam: note: --jobs %d is more than the %zu cores: %zu workers at a "
                 "time (no oversubscription)\n",
                 o.jobs, cpus.size(), cpus.size());
  int jobs = o.jobs > 0 ? o.jobs : (gpus.empty() ? int(cpus.size()) : int(gpus.size()));
  jobs = std::min<int>(jobs, int(variants.size()));
  const std::vector<WorkerSlot> slots = assignSlots(cpus, gpus, jobs);
  sum.workers = int(slots.size());
  // Each worker's share of the memory budget: together they stay within it.
  const size_t share = std::max<size_t>(1 << 20, memoryBudget() / slots.size());
  if (!o.quiet) {
    size_t gpuSlots = 0;
    for (const auto& s : slots) gpuSlots += s.cudaDevices && !s.cudaDevices->empty();
    const size_t lo = slots.back().cpus.size(), hi = slots.front().cpus.size();
    const std::string cores =
        (lo == hi ? std::to_string(lo) : std::to_string(lo) + "-" + std::to_string(hi)) +
        (hi == 1 ? " core" : " cores");
    const std::string gpu = gpuSlots ? ", " + std::to_string(gpuSlots) + " with a GPU" : "";
    std::fprintf(stderr,
                 "voxcam: sweep: %zu variants on %zu workers (%s each%s, %s of memory "
                 "each)\n",
                 variants.size(), slots.size(), cores.c_str(), gpu.c_str(),
                 formatBytes(double(share)).c_str());
  }

  Progress progress("sweep", variants.size());
  std::map<pid_t, std::pair<size_t, size_t>> running;  // pid → (slot, variant)
  std::vector<size_t> freeSlots;
  for (size_t i = slots.size(); i-- > 0;) freeSlots.push_back(i);
  size_t next = 0;
  bool cancelled = false;
  while (next < variants.size() || !running.empty()) {
    if (!cancelled && cancelRequested()) {
      cancelled = true;
      for (const auto& [pid, sv] : running) kill(pid, SIGINT);
    }
    while (!cancelled && next < variants.size() && !freeSlots.empty()) {
      const size_t slot = freeSlots.back();
      const size_t k = variants[next];
      const pid_t pid = spawn(prepare(d, k, slots[slot], o, share), slots[slot], d.errLog(k));
      if (pid < 0) throw InternalError("cannot start a worker process (fork failed)");
      freeSlots.pop_back();
      running[pid] = {slot, k};
      ++next;
    }
    if (cancelled && running.empty()) break;
    int status = 0;
    const pid_t pid = waitpid(-1, &status, WNOHANG);
    if (pid <= 0) {
      if (pid < 0 && errno == ECHILD) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      continue;
    }
    const auto it = running.find(pid);
    if (it == running.end()) continue;
    const auto [slot, k] = it->second;
    running.erase(it);
    freeSlots.push_back(slot);
    writeExit(d, k, status);
    ++sum.ran;
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) ++sum.failed;
    progress.step();
  }
  if (cancelled) throw CancelledError();
  return sum;
}

}  // namespace voxcam::sweep
