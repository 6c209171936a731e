#include "core/progress.h"

#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <mutex>

#include "core/errors.h"

namespace voxcam {

namespace {

std::atomic<int> gMode{int(ProgressMode::Auto)};
// Lock-free atomics are async-signal-safe to store from the signal handler.
std::atomic<bool> gCancel{false};
std::atomic<int> gCancelSignal{0};  // the signal that set gCancel; 0: requestCancel() or none
static_assert(std::atomic<bool>::is_always_lock_free);
static_assert(std::atomic<int>::is_always_lock_free);
// One printer at a time across every Progress: stderr is shared, and a bar interleaved with
// another thread's line is unreadable. Workers only try_lock it, so they never wait on printing.
std::mutex gPrintMutex;

constexpr int64_t kBarIntervalNs = 100'000'000;      // 100 ms
constexpr int64_t kLinesIntervalNs = 5'000'000'000;  // 5 s
constexpr int kBarWidth = 30;

// SIGTERM (timeout, CI runners, Slurm's scancel) and SIGHUP (a closed terminal) stop a command
// as Ctrl-C does: cancel, clean up the unfinished outputs, exit 128 + signal.
constexpr int kCancelSignals[] = {SIGINT, SIGTERM, SIGHUP};

extern "C" void onCancelSignal(int sig) {
  gCancelSignal.store(sig);
  gCancel.store(true);
  // A second signal of the same kind kills at once, for a loop that never ticks.
  std::signal(sig, SIG_DFL);
}

ProgressMode effectiveMode() {
  const auto m = ProgressMode(gMode.load());
  if (m != ProgressMode::Auto) return m;
  return isatty(STDERR_FILENO) ? ProgressMode::Bar : ProgressMode::Lines;
}

}  // namespace

void setProgressMode(ProgressMode m) { gMode.store(int(m)); }
ProgressMode progressMode() { return ProgressMode(gMode.load()); }

void installInterruptHandler() {
  for (const int sig : kCancelSignals) std::signal(sig, onCancelSignal);
}
bool cancelRequested() { return gCancel.load(std::memory_order_relaxed); }
int cancelSignal() { return gCancelSignal.load(); }
void requestCancel() { gCancel.store(true); }
void resetCancel() {
  gCancel.store(false);
  gCancelSignal.store(0);
}

Progress::Progress(std::string label, uint64_t total)
    : label_(std::move(label)), total_(total), start_(std::chrono::steady_clock::now()) {
  mode_ = int(effectiveMode());
}

Progress::~Progress() {
  try {
    finish();
  } catch (...) {
    // Never throw from a destructor (it may run while a CancelledError unwinds).
  }
}

bool Progress::step(uint64_t n) {
  if (cancelRequested()) return false;
  done_.fetch_add(n, std::memory_order_relaxed);
  maybeReport();
  return true;
}

void Progress::tick(uint64_t n) {
  if (!step(n)) throw CancelledError();
}

void Progress::check() const {
  if (cancelRequested()) throw CancelledError();
}

void Progress::set(uint64_t done) {
  if (cancelRequested()) throw CancelledError();
  done_.store(done, std::memory_order_relaxed);
  maybeReport();
}

void Progress::maybeReport() {
  if (mode_ == int(ProgressMode::Quiet)) return;
  const int64_t interval = mode_ == int(ProgressMode::Bar) ? kBarIntervalNs : kLinesIntervalNs;
  const int64_t now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                          std::chrono::steady_clock::now() - start_)
                          .count();
  if (now - lastReportNs_.load(std::memory_order_relaxed) < interval) return;
  std::unique_lock lock(gPrintMutex, std::try_to_lock);
  if (!lock.owns_lock()) return;
  // Re-check under the lock: another thread may have just reported.
  if (now - lastReportNs_.load(std::memory_order_relaxed) < interval || finished_) return;
  lastReportNs_.store(now, std::memory_order_relaxed);
  report(false);
}

void Progress::finish() {
  std::lock_guard lock(gPrintMutex);
  if (finished_) return;
  finished_ = true;
  if (mode_ != int(ProgressMode::Quiet)) report(true);
}

// Called with gPrintMutex held.
void Progress::report(bool final) {
  const double secs =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  uint64_t done = done_.load(std::memory_order_relaxed);
  if (final && !cancelRequested()) done = total_;
  const double frac = total_ == 0 ? (final ? 1.0 : 0.0) : std::min(1.0, double(done) / total_);
  const int pct = int(frac * 100.0);
  const char* tail = final && cancelRequested() ? " interrupted" : "";
  if (mode_ == int(ProgressMode::Bar)) {
    char bar[kBarWidth + 1];
    const int filled = int(frac * kBarWidth);
    for (int i = 0; i < kBarWidth; ++i) bar[i] = i < filled ? '#' : '.';
    bar[kBarWidth] = 0;
    std::fprintf(stderr, "\r%s [%s] %3d%% %.1f s%s%s", label_.c_str(), bar, pct, secs, tail,
                 final ? "\n" : "");
  } else {
    std::fprintf(stderr, "voxcam: %s %d%% (%.1f s)%s\n", label_.c_str(), pct, secs, tail);
  }
  std::fflush(stderr);
}

}  // namespace voxcam
