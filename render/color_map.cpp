#include "render/color_map.h"

#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

namespace voxcam::render {

namespace {

double num(const nlohmann::json& j, const char* a, const char* b, double fallback) {
  if (!j.is_object() || !j.contains(a) || !j[a].is_object() || !j[a].contains(b)) return fallback;
  const auto& v = j[a][b];
  return v.is_number() ? v.get<double>() : fallback;
}

Rgba lerp(const Rgba& a, const Rgba& b, double t) {
  t = std::clamp(t, 0.0, 1.0);
  Rgba c;
  for (int i = 0; i < 4; ++i) c[i] = uint8_t(std::lround(a[i] + (b[i] - a[i]) * t));
  return c;
}

// Shades: light at the limit, deep at the extreme.
constexpr Rgba kGougeLight{255, 150, 120, 255}, kGougeDeep{175, 0, 0, 255};
constexpr Rgba kResidualLight{150, 195, 255, 255}, kResidualDeep{15, 35, 165, 255};
constexpr Rgba kGreen{45, 185, 70, 255};

// The bar's vertical layout, bottom to top: gouge ramp, green band, residual ramp.
constexpr double kGougeFrac = 0.38, kGreenFrac = 0.24;

}  // namespace

DeviationScale deviationScaleFromMetrics(const nlohmann::json& m, std::optional<double> tol) {
  DeviationScale s;
  bool haveScallop = false, haveResidual = false;
  double residualCheck = 0;
  if (m.is_object() && m.contains("checks") && m["checks"].is_array()) {
    for (const auto& c : m["checks"]) {
      if (!c.is_object() || !c.contains("name") || !c["name"].is_string() || !c.contains("limit") ||
          !c["limit"].is_number())
        continue;
      const std::string name = c["name"].get<std::string>();
      const double limit = std::abs(c["limit"].get<double>());
      if (name.find("gouge") != std::string::npos) s.gougeLimit = limit;
      if (name.find("scallop") != std::string::npos) s.residualLimit = limit, haveScallop = true;
      if (name.find("residual") != std::string::npos) residualCheck = limit, haveResidual = true;
    }
  }
  if (!haveScallop && haveResidual) s.residualLimit = residualCheck;
  if (tol) s.gougeLimit = s.residualLimit = std::abs(*tol);
  s.maxGouge = std::abs(num(m, "gouge", "max_depth_mm", 0.0));
  s.maxResidual = std::abs(num(m, "residual", "max_mm", 0.0));
  return s;
}

Rgba deviationColor(double d, const DeviationScale& s) {
  if (!std::isfinite(d)) return {128, 128, 128, 255};
  if (d < -s.gougeLimit) {
    const double span = s.maxGouge > s.gougeLimit ? s.maxGouge - s.gougeLimit : s.gougeLimit;
    return lerp(kGougeLight, kGougeDeep, (-d - s.gougeLimit) / std::max(span, 1e-12));
  }
  if (d > s.residualLimit) {
    const double span =
        s.maxResidual > s.residualLimit ? s.maxResidual - s.residualLimit : s.residualLimit;
    return lerp(kResidualLight, kResidualDeep, (d - s.residualLimit) / std::max(span, 1e-12));
  }
  return kGreen;
}

Rgba materialColor() { return {190, 192, 198, 255}; }
Rgba partGhostColor() { return {230, 200, 60, 70}; }

std::string formatMm(double v) {
  if (std::abs(v) < 5e-13) return "0";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

std::vector<ColorBarTick> colorBarTicks(const DeviationScale& s) {
  std::vector<ColorBarTick> t;
  if (s.maxGouge > s.gougeLimit) t.push_back({-s.maxGouge, formatMm(-s.maxGouge)});
  t.push_back({-s.gougeLimit, formatMm(-s.gougeLimit)});
  t.push_back({0.0, "0"});
  t.push_back({s.residualLimit, formatMm(s.residualLimit)});
  if (s.maxResidual > s.residualLimit) t.push_back({s.maxResidual, formatMm(s.maxResidual)});
  return t;
}

namespace {

// Bar position (0 bottom .. 1 top) of a deviation value, and the value at a position.
double barPos(double d, const DeviationScale& s) {
  const double g0 = -std::max(s.maxGouge, s.gougeLimit * 2), g1 = -s.gougeLimit;
  const double r0 = s.residualLimit, r1 = std::max(s.maxResidual, s.residualLimit * 2);
  if (d <= g1) return kGougeFrac * std::clamp((d - g0) / (g1 - g0), 0.0, 1.0);
  if (d <= r0) return kGougeFrac + kGreenFrac * (d - g1) / std::max(r0 - g1, 1e-12);
  return kGougeFrac + kGreenFrac +
         (1 - kGougeFrac - kGreenFrac) * std::clamp((d - r0) / (r1 - r0), 0.0, 1.0);
}
double barValue(double p, const DeviationScale& s) {
  const double g0 = -std::max(s.maxGouge, s.gougeLimit * 2), g1 = -s.gougeLimit;
  const double r0 = s.residualLimit, r1 = std::max(s.maxResidual, s.residualLimit * 2);
  if (p <= kGougeFrac) return g0 + (g1 - g0) * p / kGougeFrac;
  if (p <= kGougeFrac + kGreenFrac) return g1 + (r0 - g1) * (p - kGougeFrac) / kGreenFrac;
  return r0 + (r1 - r0) * (p - kGougeFrac - kGreenFrac) / (1 - kGougeFrac - kGreenFrac);
}

cv::Scalar bgr(const Rgba& c) { return cv::Scalar(c[2], c[1], c[0]); }

}  // namespace

void drawColorBar(cv::Mat& img, const cv::Rect& area, const DeviationScale& s) {
  const double fs = std::clamp(area.height / 900.0, 0.32, 1.2);
  const int thick = std::max(1, int(std::lround(fs * 1.6)));
  const int titleH = int(48 * fs) + 10;
  const int barW = std::max(8, std::min(area.width / 4, int(34 * fs) + 6));
  const int x0 = area.x + 4, y0 = area.y + titleH, y1 = area.y + area.height - int(20 * fs) - 4;
  if (y1 - y0 < 20) return;
  // A white panel: close-ups fill the whole image with surface.
  cv::Rect panel(area.x - 4, area.y - 4, area.width + 8, area.height + 8);
  panel &= cv::Rect(0, 0, img.cols, img.rows);
  cv::rectangle(img, panel, {255, 255, 255}, cv::FILLED);
  cv::putText(img, "deviation mm", {area.x, area.y + int(18 * fs) + 4}, cv::FONT_HERSHEY_SIMPLEX,
              0.62 * fs, {30, 30, 30}, thick, cv::LINE_AA);
  cv::putText(img, "+ residual", {area.x, area.y + int(36 * fs) + 6}, cv::FONT_HERSHEY_SIMPLEX,
              0.5 * fs, bgr(kResidualDeep), thick, cv::LINE_AA);
  for (int y = y0; y <= y1; ++y) {
    const double p = 1.0 - double(y - y0) / (y1 - y0);
    cv::line(img, {x0, y}, {x0 + barW, y}, bgr(deviationColor(barValue(p, s), s)), 1);
  }
  cv::rectangle(img, {x0, y0}, {x0 + barW, y1}, {40, 40, 40}, 1);
  cv::putText(img, "- gouge", {area.x, y1 + int(18 * fs) + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.5 * fs,
              bgr(kGougeDeep), thick, cv::LINE_AA);
  for (const auto& t : colorBarTicks(s)) {
    const int y = int(std::lround(y1 - barPos(t.value, s) * (y1 - y0)));
    cv::line(img, {x0 + barW, y}, {x0 + barW + 6, y}, {30, 30, 30}, thick);
    cv::putText(img, t.label, {x0 + barW + 9, y + int(6 * fs)}, cv::FONT_HERSHEY_SIMPLEX, 0.52 * fs,
                {20, 20, 20}, thick, cv::LINE_AA);
  }
}

void drawCaption(cv::Mat& img, const std::string& text, int line) {
  const double fs = std::clamp(img.rows / 900.0, 0.32, 1.2);
  const int thick = std::max(1, int(std::lround(fs * 1.6)));
  const int lh = int(30 * fs) + 6;
  // Shrink long captions to stay left of the colour bar.
  double scale = 0.66 * fs;
  int base = 0;
  const double room = img.cols * (1 - kColorBarFraction) - 12 * fs - 4;
  const cv::Size sz = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, thick, &base);
  if (sz.width > room) scale *= std::max(0.3, room / sz.width);
  const cv::Size fin = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, thick, &base);
  const cv::Point org(int(10 * fs) + 2, lh * (line + 1) - int(6 * fs));
  cv::rectangle(img,
                cv::Rect(org.x - 4, org.y - fin.height - 4, fin.width + 8, fin.height + base + 8),
                {255, 255, 255}, cv::FILLED);
  cv::putText(img, text, {int(10 * fs) + 2, lh * (line + 1) - int(6 * fs)},
              cv::FONT_HERSHEY_SIMPLEX, scale, {25, 25, 25}, thick, cv::LINE_AA);
}

}  // namespace voxcam::render
