#include "planner/relief/gray.h"

#include <algorithm>

#include "core/errors.h"

namespace voxcam::relief {

namespace {

template <typename T>
void convert(const cv::Mat& in, cv::Mat& out, double scale) {
  const int ch = in.channels();
  for (int r = 0; r < in.rows; ++r) {
    const T* p = in.ptr<T>(r);
    float* q = out.ptr<float>(r);
    for (int c = 0; c < in.cols; ++c, p += ch) {
      double g, a = 1;
      if (ch == 1 || ch == 2) {
        g = p[0] * scale;
        if (ch == 2) a = p[1] * scale;
      } else {
        g = (0.114 * p[0] + 0.587 * p[1] + 0.299 * p[2]) * scale;  // OpenCV order: B, G, R
        if (ch == 4) a = p[3] * scale;
      }
      g = std::clamp(g, 0.0, 1.0);
      a = std::clamp(a, 0.0, 1.0);
      q[c] = float(a * g + (1 - a));
    }
  }
}

}  // namespace

cv::Mat grayFromDecoded(const cv::Mat& m, const std::string& where) {
  if (m.empty() || m.rows <= 0 || m.cols <= 0) throw InputError("image has no pixels", where);
  const int ch = m.channels();
  if (ch < 1 || ch > 4)
    throw InputError("unsupported image: " + std::to_string(ch) + " channels", where);
  cv::Mat out(m.rows, m.cols, CV_32FC1);
  switch (m.depth()) {
    case CV_8U:
      convert<uint8_t>(m, out, 1.0 / 255);
      break;
    case CV_16U:
      convert<uint16_t>(m, out, 1.0 / 65535);
      break;
    case CV_32F:
      convert<float>(m, out, 1.0);
      break;
    default:
      throw InputError("unsupported image sample type (8-bit, 16-bit or float expected)", where);
  }
  return out;
}

}  // namespace voxcam::relief
