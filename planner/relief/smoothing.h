#pragma once
// Smoothing of the gray image before heights (paper section II.C): the paper's 3 × 3 mask
// (1 2 1; 2 8 2; 1 2 1)/20, a Gaussian of a given sigma (pixels, or mm with an "mm" suffix),
// a median of odd size K, or none. Borders replicate the edge pixels.
#include <opencv2/core.hpp>
#include <string>

namespace voxcam::relief {

struct SmoothSpec {
  enum Kind { None, Paper, Gauss, Median } kind = Paper;
  double sigma = 1;  // Gauss: pixels (or mm when sigmaMm)
  bool sigmaMm = false;
  int k = 3;  // Median: odd kernel size ≥ 3
};

// "paper" | "none" | "gauss:SIGMA" | "gauss:SIGMAmm" | "median:K". Throws UsageError (--smooth).
SmoothSpec parseSmooth(const std::string& s);
// The paper's mask as a 3 × 3 CV_32F kernel summing to 1.
cv::Mat paperMask();
// gray: CV_32FC1. pixelMm converts a sigma in mm to pixels. Returns a new CV_32FC1 image.
cv::Mat smoothGray(const cv::Mat& gray, const SmoothSpec& spec, double pixelMm = 1);

}  // namespace voxcam::relief
