#pragma once
// Per-step timings (ms) of the last instrumented CUDA call (voxelize, ray cast, gouge-free
// update), for benchmarks. Off unless a caller sets enabled(); each instrumented call then
// appends its steps to last() (callers clear it before the region they time). Steps are CUDA events
// on the call's stream: host work between two marks (lattice indices, final z) is counted in the
// later step, as the device waits for it. Not thread-safe: one instrumented call at a time
// (benchmarks).
#include <string>
#include <vector>

namespace voxcam::cudasteps {

struct Step {
  std::string name;
  double ms = 0;
};

inline bool& enabled() {
  static bool on = false;
  return on;
}

inline std::vector<Step>& last() {
  static std::vector<Step> steps;
  return steps;
}

}  // namespace voxcam::cudasteps

#if defined(__CUDACC__)
#include <cuda_runtime.h>

#include <utility>

namespace voxcam::cudasteps {

// Marks the end of each step on a stream; a no-op unless enabled(). finish() waits for the last
// mark and appends to last(); a timer destroyed without finish() (an exception) records nothing.
class Timer {
 public:
  explicit Timer(cudaStream_t stream = nullptr) : stream_(stream), on_(enabled()) {
    if (on_) mark("");
  }
  ~Timer() {
    for (auto& e : events_) cudaEventDestroy(e.second);
  }
  Timer(const Timer&) = delete;
  Timer& operator=(const Timer&) = delete;

  void mark(const char* step) {
    if (!on_) return;
    cudaEvent_t e = nullptr;
    if (cudaEventCreate(&e) != cudaSuccess) {
      on_ = false;
      return;
    }
    cudaEventRecord(e, stream_);
    events_.emplace_back(step, e);
  }

  void finish() {
    if (!on_ || events_.size() < 2) return;
    if (cudaEventSynchronize(events_.back().second) != cudaSuccess) return;
    for (size_t k = 1; k < events_.size(); ++k) {
      float ms = 0;
      cudaEventElapsedTime(&ms, events_[k - 1].second, events_[k].second);
      last().push_back({events_[k].first, ms});
    }
  }

 private:
  cudaStream_t stream_;
  bool on_;
  std::vector<std::pair<std::string, cudaEvent_t>> events_;
};

}  // namespace voxcam::cudasteps
#endif
