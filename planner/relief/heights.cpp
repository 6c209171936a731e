#include "planner/relief/heights.h"

#include <algorithm>
#include <cmath>

#include "core/errors.h"
#include "core/parallel.h"

namespace voxcam::relief {

float ReliefGrid::minZ() const { return z.empty() ? 0.f : *std::min_element(z.begin(), z.end()); }
float ReliefGrid::maxZ() const { return z.empty() ? 0.f : *std::max_element(z.begin(), z.end()); }

ReliefGrid grayToHeights(const cv::Mat& gray, const HeightOptions& o) {
  CV_Assert(gray.type() == CV_32FC1);
  if (!(o.width > 0) || !std::isfinite(o.width))
    throw UsageError("width must be positive", "--width");
  if (!(o.depth > 0) || !std::isfinite(o.depth))
    throw UsageError("depth must be positive", "--depth");
  if (!(o.gamma > 0) || !std::isfinite(o.gamma))
    throw UsageError("gamma must be positive", "--gamma");
  if (o.height < 0 || !std::isfinite(o.height))
    throw UsageError("height must be positive", "--height");
  ReliefGrid g;
  g.cols = gray.cols;
  g.rows = gray.rows;
  g.width = o.width;
  g.height = o.height > 0 ? o.height : o.width * gray.rows / gray.cols;
  g.dx = g.footprint().pitchX();
  g.dy = g.footprint().pitchV();
  g.z.resize(size_t(g.cols) * size_t(g.rows));
  const bool linear = o.gamma == 1;
  parallelFor(
      g.rows,
      [&](int64_t rr) {
        const int r = int(rr);
        const float* p = gray.ptr<float>(r);
        for (int c = 0; c < g.cols; ++c) {
          const double v = std::clamp(double(p[c]), 0.0, 1.0);
          const double t = o.invert ? v : 1 - v;  // darkness: how deep
          g.at(c, r) = float(-o.depth * (linear ? t : std::pow(t, o.gamma)));
        }
      },
      64);
  return g;
}

}  // namespace voxcam::relief
