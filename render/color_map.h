#pragma once
// Deviation colouring with the convention users know from Fusion and VERICUT: gouge (stock surface
// inside the part, deviation < 0) red, within tolerance green, residual stock (deviation > 0) blue,
// shades deepening with magnitude; plus the colour bar and its numbers. The scale comes from
// metrics.json so the bar states exactly the limits and extremes that the metrics report.
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "render/renderer.h"

namespace voxcam::render {

// All in mm, all >= 0. Deviation d is green for −gougeLimit <= d <= residualLimit, red shades
// from −gougeLimit down to −maxGouge, blue shades from residualLimit up to maxResidual.
struct DeviationScale {
  double gougeLimit = 0.005;    // spec max_gouge_mm
  double residualLimit = 0.02;  // spec max_scallop_mm (what "finished" allows)
  double maxGouge = 0.0;        // metrics gouge.max_depth_mm
  double maxResidual = 0.0;     // metrics residual.max_mm
};

// The scale of a metrics.json: limits from "checks" (names containing "gouge" / "scallop", else
// "residual") or, when absent, from `tolerance` (both limits) or the defaults above; extremes
// from gouge.max_depth_mm and residual.max_mm. `tolerance` given wins over the checks.
DeviationScale deviationScaleFromMetrics(const nlohmann::json& metrics,
                                         std::optional<double> tolerance = {});

Rgba deviationColor(double deviationMm, const DeviationScale& scale);
Rgba materialColor();   // plain aluminium-grey stock
Rgba partGhostColor();  // translucent part

// A labelled tick of the colour bar: value in mm and the text drawn next to it.
struct ColorBarTick {
  double value;
  std::string label;
};
// Ticks, bottom to top: −maxGouge, −gougeLimit, 0, +residualLimit, +maxResidual (the extremes
// only where they lie beyond the limits).
std::vector<ColorBarTick> colorBarTicks(const DeviationScale& scale);
// Millimetres for display: 4 significant digits, no trailing zeros ("0.005", "-0.1235", "0").
std::string formatMm(double v);

// Draws the vertical colour bar with its ticks and a title into `image` inside the rectangle
// `area` (the bar on its left, labels to the right).
void drawColorBar(cv::Mat& image, const cv::Rect& area, const DeviationScale& scale);
// A caption line at the top-left (dark text on a light band).
void drawCaption(cv::Mat& image, const std::string& text, int line = 0);
// The fraction of an image width the colour bar takes (framing leaves it free).
constexpr double kColorBarFraction = 0.17;

}  // namespace voxcam::render
