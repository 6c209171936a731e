#pragma once
// Gray → heights, the paper's 2.5D point group (section III, step 3). Relief conventions of
// INTERFACES.md: columns along +X over [0, W], rows along −Y with the top row at Y = H
// (H = W·rows/cols unless given); white stays at Z = 0, black is cut to Z = −depth (invert swaps);
// gamma shapes the ramp: z = −depth · t^gamma, t the darkness in [0, 1].
#include <opencv2/core.hpp>
#include <vector>

#include "planner/relief/pixel_footprint.h"

namespace voxcam::relief {

// Heights at pixel centres (pixel_footprint.h): pixel (c, r) at x = (c + ½)·dx, y = H − (r + ½)·dy;
// mm.
struct ReliefGrid {
  int cols = 0, rows = 0;
  double width = 0, height = 0;  // mm
  double dx = 0, dy = 0;         // mm per pixel
  std::vector<float> z;          // cols·rows, column fastest, row 0 = image top
  float at(int c, int r) const { return z[size_t(c) + size_t(cols) * size_t(r)]; }
  float& at(int c, int r) { return z[size_t(c) + size_t(cols) * size_t(r)]; }
  PixelFootprint footprint() const { return {cols, rows, width, height}; }
  double xOf(int c) const { return footprint().xCentre(c); }
  double yOf(int r) const {
    const PixelFootprint p = footprint();
    return p.flatY(p.vCentre(r));
  }
  float minZ() const;
  float maxZ() const;
};

struct HeightOptions {
  double width = 0;   // mm, required > 0
  double height = 0;  // mm; 0: width·rows/cols
  double depth = 0;   // mm, required > 0
  double gamma = 1;   // > 0
  bool invert = false;
};

// gray: CV_32FC1 in [0, 1]. Throws UsageError for non-positive width, depth or gamma.
ReliefGrid grayToHeights(const cv::Mat& gray, const HeightOptions& opts);

}  // namespace voxcam::relief
