#pragma once
// Wall time of a run of consecutive steps (PlanStats::steps, MeshLiftStats::steps): each
// lap(name) appends the seconds since the previous lap, or since construction for the first.
#include <chrono>
#include <string>
#include <utility>
#include <vector>

namespace voxcam {

using StepTimes = std::vector<std::pair<std::string, double>>;

class StepLaps {
 public:
  explicit StepLaps(StepTimes& out) : out_(out), start_(std::chrono::steady_clock::now()) {}
  void operator()(const char* name) {
    const auto now = std::chrono::steady_clock::now();
    out_.emplace_back(name, std::chrono::duration<double>(now - start_).count());
    start_ = now;
  }

 private:
  StepTimes& out_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace voxcam
