#pragma once
// The self-contained review report (one HTML file, images as base64 data URIs, the deviation
// histogram as inline SVG): scene and tools, cycle time, checks with pass/fail, every metric of
// metrics.json, views, toolpath, the worst-gouge list with its close-ups, findings.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "render/color_map.h"

namespace voxcam::render {

struct ReportImage {
  std::string file;  // name in the result directory
  std::string title;
  std::vector<uint8_t> png;
};

struct ReportContent {
  nlohmann::json metrics;
  std::vector<ReportImage> images;  // views, toolpath, close-ups, developed map
  std::vector<int> closeupOf;       // indices into images of the close-ups, worst gouge first
  DeviationScale scale;
  bool hasScale = false;
  std::string glRenderer;
  double renderSeconds = 0;
};

std::string reportHtml(const ReportContent& c);

std::string base64(const std::vector<uint8_t>& bytes);
// The histogram of metrics "deviation_histogram" {min_mm, bin_mm, counts} as an SVG element
// (bars coloured like the deviation map); empty string when absent.
std::string histogramSvg(const nlohmann::json& hist, const DeviationScale& scale);

}  // namespace voxcam::render
