// Off-screen rendering: golden image, determinism, non-blank statistics, deviation colours on a
// planted gouge, colour-bar numbers against metrics.json, the developed map of a cylinder.
#include <gtest/gtest.h>

#include <cstdlib>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>

#include "core/cutter.h"
#include "core/errors.h"
#include "gcode/interpreter.h"
#include "render/color_map.h"
#include "render/render_fixture.h"
#include "render/renderer.h"
#include "render/scene_build.h"
#include "render/views.h"
#include "simulator/simulation.h"

namespace voxcam::render {
namespace {

using testing::TempDir;

const std::string kGolden =
    (std::filesystem::path(__FILE__).parent_path() / "golden" / "slot_iso_160x120.png").string();

// A 20×12×5 box with a ball-end slot (ball:4, 1.5 deep along X at Y 6), voxel 0.25.
simulator::Stock slotStock() {
  simulator::Stock stock = simulator::Stock::box(Aabb{Vec3d(0, 0, -5), Vec3d(20, 12, 0)}, 0.25);
  const std::string prog = "G21 G90\nG0 Z5\nG0 X3 Y6\nG1 Z-1.5 F300\nG1 X17\nG1 Y3\nG0 Z5\nM30\n";
  gcode::Interpreter interp;
  gcode::MoveCollector moves;
  std::istringstream in(prog);
  interp.run(in, "slot.ngc", moves);
  simulator::SimulationOptions so;
  so.backend = Backend::Cpu;
  so.progress = false;
  simulator::Simulation sim(stock, {{0, Cutter::ball(4)}}, so);
  sim.run(moves.moves);
  sim.finish();
  return stock;
}

cv::Mat renderSlot(Renderer& r, int w, int h) {
  static const simulator::Stock stock = slotStock();
  RenderMesh mesh = isoSurfaceMesh(stock.view());
  mesh.color = materialColor();
  ViewContent c;
  c.stock = &mesh;
  return renderView(r, c, parseView("iso"), w, h);
}

double psnr(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat d;
  cv::absdiff(a, b, d);
  d.convertTo(d, CV_64F);
  const cv::Scalar s = cv::mean(d.mul(d));
  const double mse = (s[0] + s[1] + s[2]) / 3;
  return mse <= 1e-12 ? 100.0 : 10 * std::log10(255.0 * 255.0 / mse);
}

bool isRed(const cv::Vec3b& p) { return p[2] > p[1] + 60 && p[2] > p[0] + 60; }
bool isGreen(const cv::Vec3b& p) { return p[1] > p[2] + 40 && p[1] > p[0] + 40; }
bool isBlue(const cv::Vec3b& p) { return p[0] > p[2] + 40 && p[0] > p[1] + 10; }

TEST(Render, ParsesViewsAndSizes) {
  EXPECT_DOUBLE_EQ(parseView("top").elevationDeg, 90);
  EXPECT_DOUBLE_EQ(parseView("front").elevationDeg, 0);
  const ViewSpec v = parseView("30,20");
  EXPECT_DOUBLE_EQ(v.azimuthDeg, 30);
  EXPECT_DOUBLE_EQ(v.elevationDeg, 20);
  EXPECT_THROW(parseView("sideways"), UsageError);
  EXPECT_THROW(parseView("10,100"), UsageError);
  EXPECT_EQ(parseSize("320x240"), std::make_pair(320, 240));
  EXPECT_THROW(parseSize("320"), UsageError);
  EXPECT_THROW(parseSize("0x10"), UsageError);
}

TEST(Render, FramingFitsTheBoundsInsideTheImage) {
  const Aabb b{Vec3d(-3, 1, 0), Vec3d(17, 9, 4)};
  for (const char* name : {"iso", "top", "front", "120,-30"}) {
    const Camera c = frameView(parseView(name), b, 4.0 / 3.0);
    double xmin = 1e9, xmax = -1e9, ymin = 1e9, ymax = -1e9;
    for (int k = 0; k < 8; ++k) {
      const Vec3d p(k & 1 ? b.max.x() : b.min.x(), k & 2 ? b.max.y() : b.min.y(),
                    k & 4 ? b.max.z() : b.min.z());
      const cv::Point2d q = c.project(p, 400, 300);
      xmin = std::min(xmin, q.x), xmax = std::max(xmax, q.x);
      ymin = std::min(ymin, q.y), ymax = std::max(ymax, q.y);
    }
    EXPECT_GE(xmin, 0) << name;
    EXPECT_LE(xmax, 400) << name;
    EXPECT_GE(ymin, 0) << name;
    EXPECT_LE(ymax, 300) << name;
    // Tight: one extent fills the image up to the 6 % margins.
    EXPECT_TRUE(xmax - xmin > 0.85 * 400 || ymax - ymin > 0.85 * 300) << name;
  }
}

TEST(Render, SimpleSceneMatchesGoldenAndIsDeterministic) {
  Renderer r;
  const cv::Mat a = renderSlot(r, 160, 120);
  ASSERT_EQ(a.cols, 160);
  ASSERT_EQ(a.rows, 120);
  const cv::Mat b = renderSlot(r, 160, 120);
  EXPECT_EQ(encodePng(a), encodePng(b)) << "two renders differ";
  {
    Renderer fresh;  // a new context gives the same bytes too
    EXPECT_EQ(encodePng(renderSlot(fresh, 160, 120)), encodePng(a));
  }
  if (std::getenv("VOXCAM_UPDATE_GOLDEN")) writePng(a, kGolden);
  const cv::Mat golden = cv::imread(kGolden, cv::IMREAD_COLOR);
  ASSERT_FALSE(golden.empty()) << kGolden << " (set VOXCAM_UPDATE_GOLDEN=1 to create it)";
  ASSERT_EQ(golden.size(), a.size());
  EXPECT_GE(psnr(a, golden), 35.0);
}

TEST(Render, ImageIsNotBlank) {
  Renderer r;
  const cv::Mat img = renderSlot(r, 320, 240);
  cv::Mat grey;
  cv::cvtColor(img, grey, cv::COLOR_BGR2GRAY);
  const double covered = double(cv::countNonZero(grey < 250)) / grey.total();
  EXPECT_GT(covered, 0.2);
  EXPECT_LT(covered, 0.9);
  cv::Scalar mean, sd;
  cv::meanStdDev(grey, mean, sd, grey < 250);
  EXPECT_GT(sd[0], 8.0) << "shading has no contrast";
  // The slot's walls and the top face differ in shade: several grey levels are present.
  double lo, hi;
  cv::minMaxLoc(grey, &lo, &hi, nullptr, nullptr, grey < 250);
  EXPECT_GT(hi - lo, 60);
}

TEST(Render, PlantedGougeIsRedFloorGreenResidualBlue) {
  TempDir tmp("gouge");
  const auto spec = testing::floorScene();
  const nlohmann::json metrics = testing::makeResultDir(tmp.path, spec);
  ASSERT_GT(metrics["gouge"]["max_depth_mm"].get<double>(), 0.4);
  const simulator::Stock stock = simulator::loadStock((tmp.path / "stock.vxs").string());
  RenderMesh mesh = isoSurfaceMesh(stock.view());
  const DeviationScale scale = deviationScaleFromMetrics(metrics);
  colorByDeviation(mesh, vertexDeviation(mesh, spec.part), scale);
  Renderer r;
  ViewContent c;
  c.stock = &mesh;
  c.scale = scale;
  const int w = 400, h = 300;
  const cv::Mat img = renderView(r, c, parseView("top"), w, h);
  const Camera cam = viewCamera(c, parseView("top"), w, h);
  auto px = [&](const Vec3d& p) {
    const cv::Point2d q = cam.project(p, w, h);
    return img.at<cv::Vec3b>(int(q.y), int(q.x));
  };
  // Inside the plunge (radius 2 at 15,4), on the faced floor, on the unfaced top.
  for (const Vec3d& p : {Vec3d(15, 4, -2.6), Vec3d(14.2, 4.5, -2.6), Vec3d(15.8, 3.3, -2.6)})
    EXPECT_TRUE(isRed(px(p))) << p.transpose() << " " << px(p);
  for (const Vec3d& p : {Vec3d(5, 4, -2), Vec3d(9, 2, -2), Vec3d(6, 7, -2)})
    EXPECT_TRUE(isGreen(px(p))) << p.transpose() << " " << px(p);
  for (const Vec3d& p : {Vec3d(5, 12.5, 0), Vec3d(15, 13, 0)})
    EXPECT_TRUE(isBlue(px(p))) << p.transpose() << " " << px(p);
  writePng(img, (tmp.path / "top.png").string());
  if (const char* keep = std::getenv("VOXCAM_RENDER_KEEP"))
    writePng(img, std::string(keep) + "/gouge_top.png");
}

TEST(Render, ColorBarNumbersAreTheMetrics) {
  const nlohmann::json m = nlohmann::json::parse(R"({
    "gouge": {"max_depth_mm": 0.61234, "volume_mm3": 1, "count": 3, "worst": []},
    "residual": {"max_mm": 2.0004, "mean_mm": 0.3, "p95_mm": 1.2, "volume_mm3": 5},
    "checks": [{"name": "max_gouge", "limit": 0.005, "value": 0.61234, "pass": false},
               {"name": "max_scallop", "limit": 0.02, "value": 0.01, "pass": true},
               {"name": "max_residual", "limit": 0.35, "value": 2.0004, "pass": false}]})");
  const DeviationScale s = deviationScaleFromMetrics(m);
  EXPECT_DOUBLE_EQ(s.gougeLimit, 0.005);
  EXPECT_DOUBLE_EQ(s.residualLimit, 0.02);
  EXPECT_DOUBLE_EQ(s.maxGouge, 0.61234);
  EXPECT_DOUBLE_EQ(s.maxResidual, 2.0004);
  const auto ticks = colorBarTicks(s);
  ASSERT_EQ(ticks.size(), 5u);
  const double expect[5] = {-0.61234, -0.005, 0, 0.02, 2.0004};
  for (int i = 0; i < 5; ++i) {
    EXPECT_DOUBLE_EQ(ticks[size_t(i)].value, expect[i]);
    // The printed label reads back as the metric to its 4 significant digits.
    EXPECT_NEAR(std::stod(ticks[size_t(i)].label), expect[i], 5e-4 * std::abs(expect[i]) + 1e-12)
        << ticks[size_t(i)].label;
  }
  EXPECT_EQ(ticks[0].label, "-0.6123");
  EXPECT_EQ(ticks[1].label, "-0.005");
  EXPECT_EQ(ticks[3].label, "0.02");
  EXPECT_EQ(ticks[4].label, "2");
  // --tolerance overrides both limits; no extremes beyond the limits → no extreme ticks.
  const DeviationScale t = deviationScaleFromMetrics(nlohmann::json::object(), 0.01);
  EXPECT_DOUBLE_EQ(t.gougeLimit, 0.01);
  EXPECT_DOUBLE_EQ(t.residualLimit, 0.01);
  EXPECT_EQ(colorBarTicks(t).size(), 3u);
  // Colours: the convention.
  const Rgba g = deviationColor(-0.3, s), ok = deviationColor(0.001, s), b = deviationColor(1, s);
  EXPECT_GT(g[0], g[1] + 100);
  EXPECT_GT(ok[1], ok[0] + 100);
  EXPECT_GT(b[2], b[0] + 100);
  // Deeper is darker.
  EXPECT_LT(deviationColor(-0.6, s)[0] + deviationColor(-0.6, s)[1],
            deviationColor(-0.01, s)[0] + deviationColor(-0.01, s)[1]);
}

TEST(Render, DevelopedMapPlacesAGougeAtItsXAndAngle) {
  // Cylinder r 5 over X 0..20: all samples on tolerance except a gouge patch at X 5..7,
  // A 80..100° (the point faces +Z at A = 90°: y = −5, z = 0).
  std::vector<DeviationSample> s;
  for (int i = 0; i <= 200; ++i)
    for (int j = 0; j < 360; ++j) {
      const double x = i * 0.1, a = degToRad(j + 0.5);
      DeviationSample d{};
      d.p[0] = float(x), d.p[1] = float(-5 * std::sin(a)), d.p[2] = float(5 * std::cos(a));
      d.n[0] = 0, d.n[1] = float(-std::sin(a)), d.n[2] = float(std::cos(a));
      const bool gouge = x >= 5 && x <= 7 && j >= 80 && j < 100;
      d.deviation = gouge ? -0.3f : 0.001f;
      s.push_back(d);
    }
  const DeviationScale scale{0.01, 0.02, 0.3, 0.5};
  const cv::Mat img = developedMap(s, 0, 20, 5, scale, 600, 400);
  ASSERT_EQ(img.cols, 600);
  int red = 0, green = 0;
  int rx0 = 1 << 20, rx1 = -1, ry0 = 1 << 20, ry1 = -1;
  const int plotW = 600 - int(600 * kColorBarFraction);
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < plotW; ++x) {
      const auto p = img.at<cv::Vec3b>(y, x);
      if (isRed(p))
        ++red, rx0 = std::min(rx0, x), rx1 = std::max(rx1, x), ry0 = std::min(ry0, y),
               ry1 = std::max(ry1, y);
      if (isGreen(p)) ++green;
    }
  EXPECT_GT(green, 20 * red);
  ASSERT_GT(red, 50);
  // The red patch sits at 5..7 of 20 along the plot and at 80..100 of 360 down it: relative
  // positions within the red box's extent (plot margins unknown here, so compare ratios).
  const double redW = rx1 - rx0 + 1, redH = ry1 - ry0 + 1;
  EXPECT_NEAR(redW / redH, (2.0 / 20) / (20.0 / 360) * double(plotW - 100) / (400 - 110), 1.0);
  if (const char* keep = std::getenv("VOXCAM_RENDER_KEEP"))
    writePng(img, std::string(keep) + "/developed.png");
}

// Signed distance of points to a box, exact.
double boxSdf(const Vec3d& p, const Vec3d& lo, const Vec3d& hi) {
  const Vec3d c = 0.5 * (lo + hi), h = 0.5 * (hi - lo);
  const Vec3d q = (p - c).cwiseAbs() - h;
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

TEST(Render, VertexDeviationIsTheSignedDistanceToThePart) {
  const Vec3d lo(0, 0, 0), hi(4, 3, 2);
  const Mesh part = testing::boxMesh(lo, hi);
  RenderMesh m;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.5, 5.5);
  std::vector<Vec3d> pts;
  for (int i = 0; i < 3000; ++i) pts.push_back(Vec3d(u(rng), u(rng) * 0.75, u(rng) * 0.5));
  // Points whose closest feature is an edge or a corner (the vote fallback) and on faces.
  for (double t : {-0.3, 0.2, 0.7}) {
    pts.push_back(Vec3d(4 + t, 3 + t, 1));
    pts.push_back(Vec3d(-t, -t, -t));
    pts.push_back(Vec3d(2, 1.5, 2 + t));
  }
  for (const auto& p : pts)
    for (int k = 0; k < 3; ++k) m.positions.push_back(float(p[k]));
  const std::vector<float> d = vertexDeviation(m, part);
  ASSERT_EQ(d.size(), pts.size());
  for (size_t i = 0; i < pts.size(); ++i) {
    const Vec3d p(m.positions[3 * i], m.positions[3 * i + 1], m.positions[3 * i + 2]);
    EXPECT_NEAR(d[i], boxSdf(p, lo, hi), 1e-5) << p.transpose();
  }
}

TEST(Render, VertexClusteringMergesSubCellDetailOnly) {
  // A 201 x 201 grid over 10 x 10 mm (0.05 mm spacing) clustered at 0.5 mm: about 20 x 20 cells.
  RenderMesh m;
  const int n = 201;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      m.positions.insert(m.positions.end(), {float(i * 0.05), float(j * 0.05), 0.0f});
      m.normals.insert(m.normals.end(), {0.0f, 0.0f, 1.0f});
    }
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const uint32_t a = uint32_t(j * n + i), b = a + 1, c = a + n, d = c + 1;
      m.indices.insert(m.indices.end(), {a, b, d, a, d, c});
    }
  const Camera cam = frameView(parseView("top"), m.bounds(), 1.0);
  const RenderMesh r = clusterVertices(m, cam, 0.5);
  EXPECT_LT(r.triangleCount(), m.triangleCount() / 50);
  EXPECT_GT(r.triangleCount(), 400u);
  const Aabb b0 = m.bounds(), b1 = r.bounds();
  EXPECT_LT((b0.min - b1.min).norm(), 0.5);
  EXPECT_LT((b0.max - b1.max).norm(), 0.5);
  for (size_t v = 0; v < r.vertexCount(); ++v) EXPECT_FLOAT_EQ(r.normals[3 * v + 2], 1.0f);
  // Deterministic.
  EXPECT_EQ(clusterVertices(m, cam, 0.5).indices, r.indices);
}

TEST(Render, ToolpathLinesSplitRapidsAndFeedsAndRotateWithA) {
  gcode::Interpreter interp;
  gcode::MoveCollector mc;
  std::istringstream in("G21 G90\nG0 Z5\nG0 X1 Y0 Z5\nG1 Z4 F100\nG1 X5\nG1 A90 F3600\nG0 Z6\n");
  interp.run(in, "t.ngc", mc);
  const ToolpathLines tp = toolpathLines(mc.moves);
  EXPECT_EQ(tp.rapids.positions.size() % 6, 0u);
  EXPECT_TRUE(tp.rapids.dashed);
  EXPECT_FALSE(tp.feeds.dashed);
  // Last feed: A 0 → 90 at tip (5, 0, 4): drawn at R_x(a)·tip, ending at (5, −4, 0).
  const auto& f = tp.feeds.positions;
  ASSERT_GE(f.size(), 6u);
  EXPECT_NEAR(f[f.size() - 3], 5, 1e-5);
  EXPECT_NEAR(f[f.size() - 2], -4, 1e-5);
  EXPECT_NEAR(f[f.size() - 1], 0, 1e-5);
  // The last rapid (Z6 at A 90) is rotated the same way.
  const auto& rp = tp.rapids.positions;
  EXPECT_NEAR(rp[rp.size() - 2], -6, 1e-5);
}

}  // namespace
}  // namespace voxcam::render
