#include "render/views.h"

#include <opencv2/imgproc.hpp>

namespace voxcam::render {

namespace {

Scene sceneOf(const ViewContent& c, int height) {
  Scene s;
  if (c.stock && !c.toolpathOnly) s.meshRefs.push_back(c.stock);
  if (!c.toolpathOnly)
    for (const RenderMesh* f : c.fixtures) s.meshRefs.push_back(f);
  if (c.ghost && !c.toolpathOnly) {
    RenderMesh g = *c.ghost;
    g.ghost = true;
    g.colors.clear();
    g.color = partGhostColor();
    s.meshes.push_back(std::move(g));
  }
  if (c.toolpath) {
    s.lines.push_back(c.toolpath->feeds);
    s.lines.push_back(c.toolpath->rapids);
    // Line widths are pixels of a ~700-pixel-high image; thicker in larger ones.
    for (auto& l : s.lines) l.width *= float(std::max(1.0, height / 700.0));
  }
  return s;
}

void decorate(cv::Mat& img, const ViewContent& c) {
  if (c.scale) {
    const int barW = int(img.cols * kColorBarFraction);
    const int top = int(img.rows * 0.08);
    drawColorBar(img, cv::Rect(img.cols - barW, top, barW - 4, int(img.rows * 0.84)), *c.scale);
  }
  if (c.toolpath) {
    // Legend: rapids dashed orange, feeds violet.
    const double fs = std::clamp(img.rows / 900.0, 0.32, 1.2);
    const int thick = std::max(1, int(std::lround(fs * 1.6)));
    const int y = img.rows - int(16 * fs) - 4, x = int(10 * fs) + 2, len = int(40 * fs) + 6;
    const auto& f = c.toolpath->feeds.color;
    const auto& r = c.toolpath->rapids.color;
    cv::line(img, {x, y}, {x + len, y}, {double(f[2]), double(f[1]), double(f[0])}, thick + 1);
    cv::putText(img, "feed", {x + len + 6, y + int(6 * fs)}, cv::FONT_HERSHEY_SIMPLEX, 0.5 * fs,
                {20, 20, 20}, thick, cv::LINE_AA);
    const int x2 = x + len + int(70 * fs) + 10;
    for (int k = 0; k < 4; ++k)
      cv::line(img, {x2 + k * len / 4, y}, {x2 + k * len / 4 + len / 8, y},
               {double(r[2]), double(r[1]), double(r[0])}, thick + 1);
    cv::putText(img, "rapid", {x2 + len + 6, y + int(6 * fs)}, cv::FONT_HERSHEY_SIMPLEX, 0.5 * fs,
                {20, 20, 20}, thick, cv::LINE_AA);
  }
  if (!c.caption.empty()) drawCaption(img, c.caption);
}

}  // namespace

int defaultSupersample(int width, int height) { return width * height <= 640 * 480 ? 3 : 2; }

Camera viewCamera(const ViewContent& c, const ViewSpec& view, int width, int height) {
  Aabb b;
  if (c.stock && !c.toolpathOnly) b.extend(c.stock->bounds());
  if (c.ghost && !c.toolpathOnly) b.extend(c.ghost->bounds());
  if (c.toolpath) b.extend(c.toolpath->feeds.bounds()), b.extend(c.toolpath->rapids.bounds());
  const std::array<double, 4> fit =
      c.scale ? std::array<double, 4>{0, 0.05, 1 - kColorBarFraction, 0.95}
              : std::array<double, 4>{0, 0.05, 1, 0.95};
  return frameView(view, b, double(width) / height, fit);
}

cv::Mat renderView(Renderer& r, const ViewContent& c, const ViewSpec& view, int width, int height) {
  const Scene s = sceneOf(c, height);
  const Camera cam = viewCamera(c, view, width, height);
  RenderOptions o;
  o.width = width, o.height = height, o.supersample = defaultSupersample(width, height);
  cv::Mat img = r.render(s, cam, o);
  decorate(img, c);
  return img;
}

cv::Mat renderCloseUp(Renderer& r, const ViewContent& c, const Vec3d& at, const Vec3d& eyeDir,
                      double halfSize, int width, int height) {
  const Scene s = sceneOf(c, height);
  const double aspect = double(width) / height;
  Camera cam = closeUpCamera(at, eyeDir, halfSize, aspect);
  if (c.scale) {
    // Shift the window so the target sits in the middle of the part left of the colour bar.
    cam.center += cam.right * (cam.halfWidth * kColorBarFraction);
  }
  RenderOptions o;
  o.width = width, o.height = height, o.supersample = defaultSupersample(width, height);
  cv::Mat img = r.render(s, cam, o);
  const cv::Point2d px = cam.project(at, width, height);
  const int rad = std::max(6, int(std::min(width, height) * 0.06));
  cv::circle(img, px, rad, {0, 0, 0}, std::max(1, width / 400), cv::LINE_AA);
  cv::circle(img, px, rad + std::max(1, width / 400), {255, 255, 255}, 1, cv::LINE_AA);
  if (c.contactRed) cv::circle(img, px, std::max(3, rad / 3), {0, 0, 230}, cv::FILLED, cv::LINE_AA);
  decorate(img, c);
  return img;
}

}  // namespace voxcam::render
