// Smoothing: the paper's mask on its Table 2 (164 at the centre pixel), Gaussian, median, parsing.
#include "planner/relief/smoothing.h"

#include <gtest/gtest.h>

#include "core/errors.h"

using namespace voxcam;
using namespace voxcam::relief;

TEST(Smoothing, PaperTable2GivesTable4Centre) {
  const float t2[5][5] = {{197, 25, 106, 156, 159},
                          {149, 40, 107, 5, 71},
                          {163, 198, 226, 223, 156},
                          {222, 37, 68, 193, 157},
                          {42, 72, 250, 41, 75}};
  cv::Mat g(5, 5, CV_32FC1);
  for (int r = 0; r < 5; ++r)
    for (int c = 0; c < 5; ++c) g.at<float>(r, c) = t2[r][c] / 255.0f;
  const cv::Mat s = smoothGray(g, parseSmooth("paper"));
  // The paper: 40·0.05 + 107·0.1 + 5·0.05 + 198·0.1 + 226·0.4 + 223·0.1 + 37·0.05 + 68·0.1 +
  // 193·0.05 = 163.75 → 164.
  EXPECT_NEAR(s.at<float>(2, 2) * 255, 163.75, 1e-3);
  EXPECT_EQ(std::lround(s.at<float>(2, 2) * 255), 164);
  // The neighbour (row 2, column 3): 107·.05 + 5·.1 + 71·.05 + 226·.1 + 223·.4 + 156·.1 + 68·.05 +
  // 193·.1 + 157·.05.
  EXPECT_NEAR(s.at<float>(2, 3) * 255,
              107 * .05 + 5 * .1 + 71 * .05 + 226 * .1 + 223 * .4 + 156 * .1 + 68 * .05 + 193 * .1 +
                  157 * .05,
              1e-3);
  const cv::Mat k = paperMask();
  EXPECT_NEAR(cv::sum(k)[0], 1.0, 1e-6);
  EXPECT_NEAR(k.at<float>(1, 1), 0.4, 1e-7);
  EXPECT_NEAR(k.at<float>(0, 0), 0.05, 1e-7);
}

TEST(Smoothing, ConstantStaysConstantAndGaussSpreadsAStep) {
  cv::Mat g(20, 20, CV_32FC1, cv::Scalar(0.3));
  for (const char* s : {"paper", "gauss:2", "median:3", "median:7", "none"}) {
    const cv::Mat o = smoothGray(g, parseSmooth(s));
    double lo, hi;
    cv::minMaxLoc(o, &lo, &hi);
    EXPECT_NEAR(lo, 0.3, 3e-3) << s;  // median:7 is 8-bit inside
    EXPECT_NEAR(hi, 0.3, 3e-3) << s;
  }
  cv::Mat step(1, 41, CV_32FC1, cv::Scalar(0));
  for (int c = 20; c < 41; ++c) step.at<float>(0, c) = 1;
  const cv::Mat o = smoothGray(step, parseSmooth("gauss:2"));
  // A Gaussian step response: Φ(0.5/σ) one half pixel past the edge… at column 20 (0.5 px in).
  EXPECT_NEAR(o.at<float>(0, 20), 0.5987, 0.01);
  EXPECT_NEAR(o.at<float>(0, 19), 0.4013, 0.01);
  // gauss in mm: 0.1 mm at 0.05 mm/px is 2 px.
  const cv::Mat m = smoothGray(step, parseSmooth("gauss:0.1mm"), 0.05);
  EXPECT_NEAR(m.at<float>(0, 20), o.at<float>(0, 20), 1e-5);
}

TEST(Smoothing, MedianRemovesASpeck) {
  cv::Mat g(9, 9, CV_32FC1, cv::Scalar(1));
  g.at<float>(4, 4) = 0;
  EXPECT_NEAR(smoothGray(g, parseSmooth("median:3")).at<float>(4, 4), 1.0, 1e-6);
  EXPECT_NEAR(smoothGray(g, parseSmooth("none")).at<float>(4, 4), 0.0, 1e-6);
}

TEST(Smoothing, BadSpecsAreUsageErrors) {
  for (const char* s :
       {"gauss", "gauss:", "gauss:-1", "gauss:1cm", "median:4", "median:1", "median:x", "blur"})
    EXPECT_THROW(parseSmooth(s), UsageError) << s;
  EXPECT_TRUE(parseSmooth("gauss:0.2mm").sigmaMm);
  EXPECT_EQ(parseSmooth("median:5").k, 5);
}
