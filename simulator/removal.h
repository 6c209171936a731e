#pragma once
// Material removal: turns Moves into CutPrimitives (straight tool motions, removal_impl.h) and
// applies them to a Stock on a backend (CPU OpenMP: removal_cpu.cpp; CUDA: removal_cuda.cu).
// Both backends run the same element math and give the same voxels.
//
// Accuracy (see removal_impl.h for the swept distance of one straight motion, exact to 0.005
// voxel): arcs and helices are cut along their chords (gcode::linearizeArc) with a chord
// tolerance of 0.01 voxel; a move that turns A is split into sub-steps of angle δ, each a straight
// motion in the frame of its mid angle, with δ chosen so that ℓ·δ/2 + Rs·δ²/8 ≤ 0.05 voxel, where
// ℓ is the farthest tool-body point from the tip that can still lie inside the material (radius
// Rs about X), so the pose error stays under 0.05 voxel everywhere material can be.
//
// Rotary convention: A turns the tool about +X relative to the workpiece (right hand, RS274):
// a tool pose (tip t, axis +Z) at angle A sits at R_x(A)·t with axis R_x(A)·Z in the workpiece
// frame, i.e. a workpiece point P is seen by the tool at R_x(−A)·P.
#include <memory>
#include <vector>

#include "core/cutter.h"
#include "core/parallel.h"
#include "gcode/move.h"
#include "simulator/collision_impl.h"
#include "simulator/removal_impl.h"
#include "simulator/stock.h"

namespace voxcam::simulator {

using detail::CutPrimitive;
using detail::PrimResult;
using detail::ToolShape;

// HD geometry of a cutter; `overlapMm` is how far the cutting body and the shank reach into each
// other (a few ramp widths, see removal_impl.h).
ToolShape makeToolShape(const Cutter& cutter, double overlapMm);

// Geometry the splitting needs: voxel size, the program's rotary axis and the material's radius
// about it.
struct PrimitiveContext {
  double voxel = 0.1;
  double materialRadius = 0;  // max distance of any material from the rotary axis (mm)
  uint32_t axis = 0;          // 0: A (about X), 1: B (about Y): CutPrimitive::axis
};

// Appends the primitives of one move (line, arc/helix, with or without A or B). Throws
// ResourceError when a move needs more than 10^7 of them, InputError when the move turns a rotary
// axis other than ctx.axis (or C).
void appendPrimitives(const gcode::Move& m, uint32_t moveIndex, uint32_t toolIndex,
                      const ToolShape& tool, const PrimitiveContext& ctx,
                      std::vector<CutPrimitive>& out);

class RemovalBackend {
 public:
  virtual ~RemovalBackend() = default;
  // Applies the primitives in order (the result equals applying them one at a time) and stores
  // each primitive's finding flags in results[i].
  virtual void apply(const CutPrimitive* prims, size_t n, PrimResult* results) = 0;
  // Makes the host Stock current (the CUDA backend keeps the grid on the device until then).
  virtual void sync() = 0;
  // sync() then Stock::compact(), with the same voxels, attribution and allocated bricks (the
  // pool slots may differ); the CUDA backend classifies the bricks on the device and downloads
  // only the bricks it wrote that stay allocated.
  virtual void syncAndCompact() = 0;
  // Primitives per apply() when SimulationOptions::batchPrimitives is 0: the CPU's 8192 keeps a
  // batch short (cancel); the GPU wants fewer, larger batches (fixed cost per batch).
  virtual size_t preferredBatch() const = 0;
  virtual Backend backend() const = 0;
  // Engagement recording (issue 25, removal_impl.h EngageView): from the next apply() on, every
  // voxel a primitive lowers adds its removed material to its move's bins; nullptr stops it. The
  // view's arrays must outlive the calls. Only the CPU backend records (false: not supported).
  virtual bool setEngagement(const detail::EngageView* view) {
    (void)view;
    return false;
  }
  // The collision check (collision_impl.h, collision.h) of n primitives against the stock as it
  // is now, on this backend (the CUDA backend on its device grid); shapes by CutPrimitive::tool
  // (nShapes), the cutter class from the backend's tool shapes.
  virtual void check(const CutPrimitive* prims, size_t n, const detail::CheckShape* shapes,
                     size_t nShapes, double horizon, detail::CheckResult* out) = 0;
};

// `rotaryAxis`: the axis every primitive turns about (CutPrimitive::axis); the brick ranges use
// the material's radius about it (Stock::materialRadius).
std::unique_ptr<RemovalBackend> makeCpuRemoval(Stock& stock, std::vector<ToolShape> tools,
                                               uint32_t rotaryAxis = 0);
// Throws UsageError when CUDA is not built or no device is present.
std::unique_ptr<RemovalBackend> makeCudaRemoval(Stock& stock, std::vector<ToolShape> tools,
                                                uint32_t rotaryAxis = 0);
// Resolves Auto (core/parallel.h) and builds that backend.
std::unique_ptr<RemovalBackend> makeRemoval(Backend requested, Stock& stock,
                                            std::vector<ToolShape> tools, uint32_t rotaryAxis = 0);

}  // namespace voxcam::simulator
