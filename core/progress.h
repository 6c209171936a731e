#pragma once
// Progress reporting for long operations: a bar on a terminal, periodic lines in logs, silence
// with --quiet. Also the interrupter: long loops call tick(), which throws CancelledError once
// Ctrl-C was pressed or SIGTERM/SIGHUP arrived (installInterruptHandler), so outputs are never left
// half-written.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <string>

namespace voxcam {

enum class ProgressMode { Auto, Bar, Lines, Quiet };

void setProgressMode(ProgressMode m);   // Auto: Bar when stderr is a terminal, else Lines
ProgressMode progressMode();
void installInterruptHandler();  // SIGINT, SIGTERM and SIGHUP set the cancel flag
bool cancelRequested();
int cancelSignal();  // the signal that set it (0: requestCancel or none)
void requestCancel();
void resetCancel();                     // clears the flag (tests; a new job in one process)

class Progress {
 public:
  Progress(std::string label, uint64_t total);
  ~Progress();  // finishes the line
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  // Adds `n` units done; thread-safe; reports at most every 100 ms (bar) / 5 s (lines).
  // Throws CancelledError when cancellation was requested.
  void tick(uint64_t n = 1);
  // The same without throwing, for OpenMP regions (an exception must not leave one): returns
  // false once cancelled; skip the remaining work and call check() after the loop.
  bool step(uint64_t n = 1);
  void check() const;  // throws CancelledError when cancellation was requested
  void set(uint64_t done);
  void finish();       // prints the final line/bar (once); the destructor calls it

 private:
  void maybeReport();
  void report(bool final);
  int mode_ = 0;  // the resolved ProgressMode (Auto decided at construction)
  std::string label_;
  uint64_t total_;
  std::atomic<uint64_t> done_{0};
  std::atomic<int64_t> lastReportNs_{0};
  std::chrono::steady_clock::time_point start_;
  bool finished_ = false;
};

}  // namespace voxcam
