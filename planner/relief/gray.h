#pragma once
// Decoded image → gray in [0, 1] (CV_32FC1, white = 1). Gray = 0.299 R + 0.587 G + 0.114 B (paper
// section II.B) computed here in floating point, so 16-bit images keep their depth resolution
// (cv::cvtColor would round to the input depth). Alpha is composited over white: transparent
// pixels are background and stay at the top surface.
#include <opencv2/core.hpp>

namespace voxcam::relief {

// `decoded`: 1, 2 (gray + alpha), 3 (BGR) or 4 (BGRA) channels of CV_8U, CV_16U or CV_32F (float
// taken as already in [0, 1], clamped). Throws InputError naming `where` for anything else.
cv::Mat grayFromDecoded(const cv::Mat& decoded, const std::string& where = "image");

}  // namespace voxcam::relief
