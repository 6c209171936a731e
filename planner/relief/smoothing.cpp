#include "planner/relief/smoothing.h"

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"

namespace voxcam::relief {

SmoothSpec parseSmooth(const std::string& s) {
  SmoothSpec sp;
  auto num = [&](const std::string& v) {
    size_t used = 0;
    double d = 0;
    try {
      d = std::stod(v, &used);
    } catch (...) {
      used = 0;
    }
    if (used == 0)
      throw UsageError("bad smoothing '" + s + "' (expected a number after ':')", "--smooth");
    return std::make_pair(d, v.substr(used));
  };
  if (s == "paper") {
    sp.kind = SmoothSpec::Paper;
  } else if (s == "none") {
    sp.kind = SmoothSpec::None;
  } else if (s.rfind("gauss:", 0) == 0) {
    sp.kind = SmoothSpec::Gauss;
    auto [d, rest] = num(s.substr(6));
    if (rest == "mm")
      sp.sigmaMm = true;
    else if (!rest.empty() && rest != "px")
      throw UsageError("bad smoothing '" + s + "' (sigma unit px or mm)", "--smooth");
    if (!(d > 0) || !std::isfinite(d)) throw UsageError("gauss sigma must be positive", "--smooth");
    sp.sigma = d;
  } else if (s.rfind("median:", 0) == 0) {
    sp.kind = SmoothSpec::Median;
    auto [d, rest] = num(s.substr(7));
    if (!rest.empty() || d != std::floor(d) || d < 3 || int(d) % 2 == 0 || d > 255)
      throw UsageError("median size must be an odd integer from 3 to 255", "--smooth");
    sp.k = int(d);
  } else {
    throw UsageError(
        "unknown smoothing '" + s + "' (expected paper, gauss:SIGMA, median:K or none)",
        "--smooth");
  }
  return sp;
}

cv::Mat paperMask() {
  cv::Mat k = (cv::Mat_<float>(3, 3) << 1, 2, 1, 2, 8, 2, 1, 2, 1);
  return k / 20.0f;
}

cv::Mat smoothGray(const cv::Mat& gray, const SmoothSpec& sp, double pixelMm) {
  CV_Assert(gray.type() == CV_32FC1);
  cv::Mat out;
  switch (sp.kind) {
    case SmoothSpec::None:
      out = gray.clone();
      break;
    case SmoothSpec::Paper:
      cv::filter2D(gray, out, CV_32F, paperMask(), cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
      break;
    case SmoothSpec::Gauss: {
      const double sigma = sp.sigmaMm ? sp.sigma / pixelMm : sp.sigma;
      cv::GaussianBlur(gray, out, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
      break;
    }
    case SmoothSpec::Median:
      if (sp.k <= 5) {
        cv::medianBlur(gray, out, sp.k);  // float supported for 3 and 5
      } else {
        // OpenCV's large medians are 8-bit only: the result is quantised to 1/255.
        cv::Mat g8, m8;
        gray.convertTo(g8, CV_8U, 255.0);
        cv::medianBlur(g8, m8, sp.k);
        m8.convertTo(out, CV_32F, 1.0 / 255);
      }
      break;
  }
  return out;
}

}  // namespace voxcam::relief
