#pragma once
// The standard pictures of a verification: a stock view (deviation-coloured with its colour bar,
// or plain material), optionally with the part as a ghost and the toolpath overlaid (on the stock
// or alone), and close-ups of single points (worst gouges) with a caption and a marker.
#include <optional>
#include <string>
#include <vector>

#include "render/color_map.h"
#include "render/renderer.h"
#include "render/scene_build.h"

namespace voxcam::render {

struct ViewContent {
  const RenderMesh* stock = nullptr;        // coloured per vertex or plain
  const RenderMesh* ghost = nullptr;        // part, drawn translucent
  std::vector<const RenderMesh*> fixtures;  // drawn as they are (grey), in every view
  const ToolpathLines* toolpath = nullptr;  // overlay
  bool toolpathOnly = false;                // lines without the stock
  std::optional<DeviationScale> scale;      // draws the colour bar when set
  std::string caption;
  bool contactRed = false;  // close-ups: the marked point is a contact (a red dot in the ring)
};

// Supersampling for an image size: 3× for small images (tests, thumbnails), else 2×.
int defaultSupersample(int width, int height);

cv::Mat renderView(Renderer& r, const ViewContent& c, const ViewSpec& view, int width, int height);
// The camera renderView uses (to locate world points in its image).
Camera viewCamera(const ViewContent& c, const ViewSpec& view, int width, int height);

// A close-up around `at` (mm) of radius halfSize, seen from eyeDir; a ring marks `at`.
cv::Mat renderCloseUp(Renderer& r, const ViewContent& c, const Vec3d& at, const Vec3d& eyeDir,
                      double halfSize, int width, int height);

}  // namespace voxcam::render
