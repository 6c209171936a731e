#pragma once
// Off-screen rendering of triangle meshes and line sets through OSMesa (Mesa's software GL,
// gallium llvmpipe when available): orthographic cameras (iso / top / front / azimuth,elevation),
// automatic framing, per-pixel Phong shading, anti-aliasing by supersampling + INTER_AREA
// downscaling, translucent "ghost" meshes and toolpath lines. Images are BGR cv::Mat (OpenCV's
// order), deterministic on one machine: the same scene renders to the same bytes.
#include <array>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/file_io.h"
#include "core/math.h"

namespace voxcam::render {

using Rgba = std::array<uint8_t, 4>;

// An indexed triangle mesh ready for the GL: float positions and unit normals (xyz per vertex),
// optional per-vertex colours (rgba per vertex; empty: `color` for all).
struct RenderMesh {
  std::vector<float> positions;
  std::vector<float> normals;
  std::vector<uint8_t> colors;
  std::vector<uint32_t> indices;  // 3 per triangle, counter-clockwise = outward
  Rgba color{200, 200, 205, 255};
  bool ghost = false;  // drawn translucent (alpha from color[3]) after opaque meshes
  // Closed and outward: back faces are culled (they are hidden anyway), which spares llvmpipe
  // the setup of about half the triangles. Set false for open surfaces seen from both sides.
  bool closed = true;

  size_t vertexCount() const { return positions.size() / 3; }
  size_t triangleCount() const { return indices.size() / 3; }
  Aabb bounds() const;
};

// Line segments (pairs of end points, xyz each), one colour and width.
struct RenderLines {
  std::vector<float> positions;
  Rgba color{0, 0, 0, 255};
  float width = 1.5f;  // pixels of the final image
  bool dashed = false;
  Aabb bounds() const;
};

struct Scene {
  std::vector<RenderMesh> meshes;
  std::vector<const RenderMesh*> meshRefs;  // drawn like `meshes`, not copied (large stocks)
  std::vector<RenderLines> lines;
  bool linesOnTop = false;  // lines ignore depth (toolpath shown through the stock)
  Aabb bounds() const;      // of meshes and lines
};

// A named viewing direction: the eye looks at the target from azimuth (degrees from −Y towards
// +X) and elevation (degrees above the XY plane). iso = 45,35.264; top = 0,90; front = 0,0.
struct ViewSpec {
  std::string name;
  double azimuthDeg = 45;
  double elevationDeg = 35.264;
};
// Parses "iso" | "top" | "front" | "right" | "left" | "back" | "bottom" | "AZ,EL" | "AZ:EL"; throws
// UsageError naming the value otherwise.
ViewSpec parseView(const std::string& s);

// Orthographic camera: world window halfWidth × halfHeight mm about `center` seen along −eyeDir.
struct Camera {
  Vec3d center = Vec3d::Zero();
  Vec3d eyeDir = Vec3d(0, 0, 1);  // unit, from the scene towards the eye
  Vec3d right = Vec3d(1, 0, 0), up = Vec3d(0, 1, 0);
  double halfWidth = 1, halfHeight = 1;
  // Near clipping distance in front of `center` along eyeDir (mm); < 0: no near clipping beyond
  // the scene's own extent (close-ups use it to cut away material between the eye and the target).
  double nearDistance = -1;

  // Pixel (x right, y down) of world point p in an image of w × h.
  cv::Point2d project(const Vec3d& p, int w, int h) const;
};

// The camera for `view` that fits `bounds` into the image rectangle `fit` (fractions of the
// image: x0, y0, x1, y1, y down) of an image with aspect w/h, leaving `margin` of it free.
Camera frameView(const ViewSpec& view, const Aabb& bounds, double aspect,
                 const std::array<double, 4>& fit = {0, 0, 1, 1}, double margin = 0.06);
// A close-up of the `halfSize` mm neighbourhood of `target`, seen from eyeDir.
Camera closeUpCamera(const Vec3d& target, const Vec3d& eyeDir, double halfSize, double aspect);

struct RenderOptions {
  int width = 1280, height = 960;        // final image, pixels
  int supersample = 2;                   // rendered at k× and downscaled (anti-aliasing); 1 = off
  cv::Scalar background{255, 255, 255};  // BGR
  // Meshes with more triangles than this fraction of the final image's pixels are first
  // simplified by vertex clustering on a view-aligned grid of `clusterPixels` final pixels
  // (llvmpipe's geometry stage is single-threaded; sub-pixel triangles add cost, not detail).
  // <= 0: never.
  double decimateAbove = 0;
  double clusterPixels = 1.0;
};

// Vertex clustering (Rossignac–Borrel) on the camera-aligned grid of cell `cellMm`: vertices in a
// cell merge into their mean (normals and colours averaged), collapsed triangles are dropped.
// Deterministic (clusters numbered in vertex order).
RenderMesh clusterVertices(const RenderMesh& m, const Camera& cam, double cellMm);

// One OSMesa context, reused for every image it renders (not thread-safe: one per thread).
class Renderer {
 public:
  // Throws ResourceError when no OSMesa context can be created.
  Renderer();
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Renders the scene; returns a BGR 8UC3 image of opts.width × opts.height. Throws UsageError
  // for a size outside 1..8192 per side, ResourceError when the GL refuses the buffer.
  cv::Mat render(const Scene& scene, const Camera& camera, const RenderOptions& opts);

  std::string glRenderer() const;  // GL_RENDERER string, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Parses "WxH" (e.g. "1280x960"); throws UsageError.
std::pair<int, int> parseSize(const std::string& s);

// PNG bytes (OpenCV, fixed compression settings) and a file written with core's writeFileAtomic
// (core/file_io.h); throws ResourceError when it cannot be written.
std::vector<uint8_t> encodePng(const cv::Mat& image);
void writePng(const cv::Mat& image, const std::string& path);

}  // namespace voxcam::render
