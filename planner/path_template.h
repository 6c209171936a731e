#pragma once
// Path templates (Tarbutton et al. 2013, section 4.3): a zigzag or one-way raster at any angle over
// a region of the machining plane, with the row interval from an overlap (eq. 4.9) or a target
// scallop height. The template is 2D; the gouge-free update gives each point its height.
#include <vector>

#include "core/cutter.h"
#include "core/height_map.h"

namespace voxcam::planner {

enum class Milling { Zigzag, Climb, Conventional };

// Eq. 4.9, reading the overlap O as the overlapped fraction of the cutter diameter: I = 2·R·(1 − O).
// Throws InputError for O outside [0, 1).
double intervalFromOverlap(const Cutter& cutter, double overlap);
// Row interval leaving a scallop of height h on a plane: 2·widthAt(h) (for a ball
// s = 2√(2Rh − h²)), capped at 95 % of the diameter so flat and bull cutters still overlap.
// Throws InputError for h ≤ 0.
double intervalFromScallop(const Cutter& cutter, double h);

// Cells of a HeightMap layout where the template may place CL points.
struct Region {
  HeightMap layout;               // geometry (its z is unused)
  std::vector<uint8_t> inside;    // nx·ny
  bool contains(double x, double y) const;  // nearest cell
  size_t count() const;
};
// Cells holding part (non-NaN) grown by `grow` mm (the tool radius: the cutter reaches the edge).
Region silhouetteRegion(const HeightMap& part, double grow);
// Cells holding blank material (non-NaN).
Region materialRegion(const HeightMap& blank);

struct RasterOptions {
  double angleDeg = 0;      // row direction from +x, counter-clockwise
  double interval = 1;      // mm between rows
  double pointStep = 0;     // mm between points along a row; 0: half the map spacing
  Milling milling = Milling::Zigzag;  // climb/conventional assume a clockwise (M3) spindle
};

// One run of consecutive template points inside the region, all in one row.
struct TemplatePass {
  int row = 0;
  std::vector<Vec2d> pts;
};
// Rows across the region, clipped to it, in machining order (zigzag rows alternate direction;
// climb feeds so that the uncut side is on the left, conventional on the right). Throws
// InputError for a non-positive interval or step.
std::vector<TemplatePass> rasterTemplate(const Region& region, const RasterOptions& opts);

}  // namespace voxcam::planner
