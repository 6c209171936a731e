#pragma once
// Building render scenes from voxcam data: the stock's iso-surface (marching cubes on the byte
// grid, normals from the SDF gradient), meshes, per-vertex deviation against the part (exact
// signed distance through the CGAL AABB tree), toolpath lines, the deviation samples file of
// `voxcam verify` (deviation.bin) and the developed (unrolled) deviation map of cylinder stock.
#include <string>
#include <vector>

#include "core/mesh.h"
#include "core/sdf_grid_view.h"
#include "gcode/move.h"
#include "render/color_map.h"
#include "render/renderer.h"

namespace voxcam::render {

// The 128 iso-surface of `grid` with unit normals = −∇byte (out of the material), falling back to
// the area-weighted face normal where the gradient vanishes.
RenderMesh isoSurfaceMesh(const SdfGridView& grid);
// A Mesh with area-weighted vertex normals.
RenderMesh toRenderMesh(const Mesh& mesh);

// Signed distance (mm, < 0 inside the part) from every vertex of `m` to `part`: the deviation of
// the stock surface (< 0 gouge, > 0 residual). OpenMP threads; deterministic.
std::vector<float> vertexDeviation(const RenderMesh& m, const Mesh& part);
// Per-vertex colours from deviations.
void colorByDeviation(RenderMesh& m, const std::vector<float>& dev, const DeviationScale& scale);

// The toolpath as two line sets, rapids (dashed, orange) and feeds/arcs (solid, violet), in the
// stock's frame: a move at A = a is drawn at R_x(a)·tip (simulator/removal_impl.h's convention),
// moves that turn A subdivided every 2°. The program's first move (from the unknown start) is
// left out. Arcs are linearised to `chordTol` mm.
struct ToolpathLines {
  RenderLines rapids, feeds;
};
ToolpathLines toolpathLines(const gcode::MoveList& moves, double chordTol = 0.01);

// deviation.bin (simulator/verify_job.h): header "VXDEV1\0\0" + u64 count, then per sample
// x y z nx ny nz deviation_mm (float32) and the source line (int32), little endian.
struct DeviationSample {
  float p[3];
  float n[3];
  float deviation;  // mm, > 0 residual, < 0 gouge
  int32_t line;     // 0 = none
};
// Throws InputError (path) for a missing, truncated or malformed file.
std::vector<DeviationSample> readDeviationFile(const std::string& path);
// Writes through a temporary name (tests, tools).
void writeDeviationFile(const std::string& path, const std::vector<DeviationSample>& s);

// The developed map of a cylinder stock about X: columns X from x0 to x1, rows the A angle at
// which the point faces +Z (0° top row to 360° bottom; angle = atan2(−y, z), matching R_x(a)),
// each pixel the worst deviation of the radial-facing samples in it (gouge first, else the
// mean), gaps filled from neighbours; axes, ticks and the colour bar drawn. Returns BGR.
cv::Mat developedMap(const std::vector<DeviationSample>& samples, double x0, double x1,
                     double radius, const DeviationScale& scale, int width, int height);

}  // namespace voxcam::render
