// Gray → heights on synthetic images with known depths (ramp, cone, hemispherical bump, steps),
// sizes and conventions (INTERFACES.md relief), invert, gamma; the elliptic arch of eq. 1.
#include "planner/relief/heights.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/errors.h"
#include "planner/relief/arch.h"

using namespace voxcam;
using namespace voxcam::relief;

namespace {

cv::Mat image(int cols, int rows, const std::function<double(int, int)>& g) {
  cv::Mat m(rows, cols, CV_32FC1);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) m.at<float>(r, c) = float(g(c, r));
  return m;
}

}  // namespace

TEST(Heights, LinearRampAndSizes) {
  // Gray rises left to right: black (−D) at the left edge, white (0) at the right.
  const int cols = 101, rows = 51;
  const cv::Mat g = image(cols, rows, [&](int c, int) { return c / double(cols - 1); });
  HeightOptions o;
  o.width = 50;
  o.depth = 3;
  const ReliefGrid h = grayToHeights(g, o);
  EXPECT_DOUBLE_EQ(h.width, 50);
  EXPECT_NEAR(h.height, 50.0 * rows / cols, 1e-12);
  EXPECT_NEAR(h.dx, 50.0 / cols, 1e-12);
  EXPECT_NEAR(h.at(0, 10), -3.0, 1e-6);
  EXPECT_NEAR(h.at(cols - 1, 10), 0.0, 1e-6);
  EXPECT_NEAR(h.at(50, 20), -1.5, 1e-6);
  // Pixel centres: column c at (c + ½)·dx, row 0 at the top (y = H − dy/2).
  EXPECT_NEAR(h.xOf(0), 0.5 * h.dx, 1e-12);
  EXPECT_NEAR(h.yOf(0), h.height - 0.5 * h.dy, 1e-12);
  o.height = 10;  // explicit height: anisotropic pixels
  EXPECT_NEAR(grayToHeights(g, o).dy, 10.0 / rows, 1e-12);
  o.height = 0;
  o.invert = true;
  EXPECT_NEAR(grayToHeights(g, o).at(0, 3), 0.0, 1e-6);
  EXPECT_NEAR(grayToHeights(g, o).at(cols - 1, 3), -3.0, 1e-6);
  o.invert = false;
  o.gamma = 2;
  EXPECT_NEAR(grayToHeights(g, o).at(50, 3), -3.0 * 0.25, 1e-6);
}

TEST(Heights, ConeBumpAndSteps) {
  const int n = 81;
  const double W = 40, D = 4, px = W / n;
  // Cone: depth proportional to the distance from the centre, black at radius 20 mm.
  auto dist = [&](int c, int r) { return std::hypot((c + 0.5) * px - 20, (r + 0.5) * px - 20); };
  const cv::Mat cone =
      image(n, n, [&](int c, int r) { return 1 - std::min(1.0, dist(c, r) / 20); });
  HeightOptions o;
  o.width = W;
  o.depth = D;
  const ReliefGrid hc = grayToHeights(cone, o);
  for (int c : {5, 20, 40, 60})
    EXPECT_NEAR(hc.at(c, 40), -D * std::min(1.0, dist(c, 40) / 20), 1e-5) << c;
  // Hemispherical bump of radius D = 4 mm standing up from the floor −D: white at its top.
  const cv::Mat bump = image(n, n, [&](int c, int r) {
    const double d = dist(c, r);
    return d < D ? std::sqrt(D * D - d * d) / D : 0.0;
  });
  const ReliefGrid hb = grayToHeights(bump, o);
  EXPECT_NEAR(hb.at(40, 40), -D + std::sqrt(D * D - dist(40, 40) * dist(40, 40)), 1e-5);
  EXPECT_NEAR(hb.at(44, 40), -D + std::sqrt(D * D - dist(44, 40) * dist(44, 40)), 1e-5);
  EXPECT_NEAR(hb.at(0, 0), -D, 1e-6);
  // Steps: four gray levels → four depths.
  const cv::Mat steps = image(n, 8, [&](int c, int) { return std::floor(c * 4.0 / n) / 3; });
  const ReliefGrid hs = grayToHeights(steps, o);
  EXPECT_NEAR(hs.at(5, 2), -D, 1e-6);
  EXPECT_NEAR(hs.at(25, 2), -D * 2 / 3, 1e-5);
  EXPECT_NEAR(hs.at(45, 2), -D / 3, 1e-5);
  EXPECT_NEAR(hs.at(75, 2), 0, 1e-6);
}

TEST(Heights, BadOptions) {
  const cv::Mat g(4, 4, CV_32FC1, cv::Scalar(0.5));
  HeightOptions o;
  o.width = 0;
  o.depth = 1;
  EXPECT_THROW(grayToHeights(g, o), UsageError);
  o.width = 1;
  o.depth = 0;
  EXPECT_THROW(grayToHeights(g, o), UsageError);
  o.depth = 1;
  o.gamma = 0;
  EXPECT_THROW(grayToHeights(g, o), UsageError);
}

TEST(Arch, EquationOneWalksTheEllipse) {
  const double a = 30, b = 8, d = degToRad(2.0);
  const auto p = ellipsePoints(a, b, d, 90);
  for (int i : {0, 10, 45, 90}) {
    EXPECT_NEAR(p[size_t(i)].x(), a * std::cos(i * d), 1e-9) << i;
    EXPECT_NEAR(p[size_t(i)].y(), b * std::sin(i * d), 1e-9) << i;
  }
}

TEST(Arch, ReliefRidesOnTheArchAlongItsNormal) {
  // Flat white image on the arch: heights are the ellipse; a uniform depth moves it inward along
  // the normal, i.e. the arch offset: at the crown straight down by the depth.
  const int n = 121;
  const cv::Mat white(10, n, CV_32FC1, cv::Scalar(1)), gray(10, n, CV_32FC1, cv::Scalar(0.5));
  HeightOptions o;
  o.width = 60;
  o.depth = 2;
  const ArchSpec arch = parseArch("ellipse:40,10,0.25");
  const ReliefGrid w = applyArch(grayToHeights(white, o), arch);
  for (int c : {0, 30, 60, 100}) {
    const double x = w.xOf(c) - 30;
    EXPECT_NEAR(w.at(c, 4), 10 * std::sqrt(1 - x * x / 1600) - 10, 2e-3) << c;
  }
  const ReliefGrid g = applyArch(grayToHeights(gray, o), arch);
  EXPECT_NEAR(g.at(60, 4), -1.0, 1e-3);  // crown: normal is +Z
  // Away from the crown the offset surface lies 1 mm inside the ellipse along its normal: check the
  // distance from a resampled point to the ellipse (by dense sampling) is 1 mm.
  const double x = g.xOf(100), z = g.at(100, 4);
  double best = kInf;
  for (int k = 0; k <= 200000; ++k) {
    const double t = kPi * k / 200000;
    best = std::min(best, std::hypot(40 * std::cos(t) + 30 - x, 10 * std::sin(t) - 10 - z));
  }
  EXPECT_NEAR(best, 1.0, 2e-3);
  EXPECT_THROW(applyArch(grayToHeights(white, o), parseArch("ellipse:20,5")),
               UsageError);  // a < W/2
  for (const char* s :
       {"circle:1,2", "ellipse:1", "ellipse:1,x", "ellipse:-1,2", "ellipse:1,2,3,4"})
    EXPECT_THROW(parseArch(s), UsageError) << s;
}
