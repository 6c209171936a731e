#pragma once
// CL points of the flat relief by the inverse offset method (paper section IV.A, eq. 4): the tip
// height is the largest (surface + inverted tool surface) over the tool's footprint, on the fine
// grid (grid_drop.h: the planner's exact-distance stencil of Cutter::heightAt with block pruning),
// so ball, flat, vee, bull and generalized cutters work. CL points sit on grid samples.
// Passes run along U (x, rows of constant y) or V (y, columns of constant x), stepover apart,
// with a CL point on every grid sample along the pass (the chord rule thins them afterwards).
// Beyond the span [0, W] × [0, H] the top Z = 0 stays: no CL point and no move between two of
// them reaches into it (span_edge.h; a move's ends are raised by its dip under the floor).
#include <vector>

#include "core/cutter.h"
#include "core/math.h"
#include "core/parallel.h"
#include "core/progress.h"
#include "planner/relief/field_grid.h"

namespace voxcam::relief {

enum class PassDir { U, V };

struct PassOptions {
  double stepover = 1;  // mm between passes (arc length on the cylinder's surface)
  PassDir dir = PassDir::U;
  Backend backend = Backend::Cpu;
  Progress* progress = nullptr;  // ticked once per CL point when given
};

// Pass positions across [a, b]: n + 1 evenly spaced values, n = ceil((b − a) / stepover).
std::vector<double> passPositions(double a, double b, double stepover);

// Dense CL passes (x, y, tip z), in order along each pass (not yet zigzagged). Throws UsageError
// for stepover ≤ 0.
std::vector<std::vector<Vec3d>> flatClPasses(const FieldGrid& f, const Cutter& cutter,
                                             const PassOptions& o);

}  // namespace voxcam::relief
