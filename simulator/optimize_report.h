#pragma once
// report.html of `voxcam optimize` (issue 25): the cycle-time saving at the top, the proof, and
// a chart along the program (time on x) of the engagement angle, the max chip thickness and the
// feed before and after, from metrics' "feed_optimization" block (inline SVG, no images).
#include <nlohmann/json.hpp>
#include <string>

namespace voxcam::simulator {

// Writes the report through a temporary name renamed on success. Throws InputError when the
// file cannot be written.
void writeOptimizeReport(const nlohmann::json& metrics, const std::string& path);

}  // namespace voxcam::simulator
