#pragma once
// The inverse offset (paper eq. 4) on a regular grid with exact block pruning: the tip height at a
// grid sample is max over footprint cells of z(cell) − h(cell), h the cutter's height above its
// tip at the cell's exact distance (Cutter::heightAt, rounded down to float as in the planner's
// stencil). The grid is tiled in 8 × 8 blocks holding their highest z; a block cannot raise the
// maximum when its highest z minus the cutter height at its nearest cell is not above the best
// value found so far (h grows with the distance), so it is skipped; and the search box itself
// shrinks to the distance beyond which the cutter height exceeds the local relief above that best
// value. Same result as visiting every cell (tested against the planner's dropPoints), typically
// several times faster on reliefs.
#include <vector>

#include "core/cutter.h"
#include "planner/relief/field_grid.h"

namespace voxcam::relief {

class GridDrop {
 public:
  // Cells may be rectangular (sx ≠ sv: the distances are exact either way; the nearest cell of a
  // block is still its clamped index). Throws InternalError for cells ≤ 0. shrink > 0 uses the
  // profile h(max(0, r − shrink)) out to radius + shrink: the highest tip height any position
  // within `shrink` of the sample can need (h grows with r), which bounds a straight move between
  // samples.
  GridDrop(const FieldGrid& f, const Cutter& cutter, double shrink = 0);
  // Tip height for the tool on sample (i, j) (may lie outside the grid: no material there);
  // `hint` (in/out) is the cell that decided the previous call, tried first.
  float tipZ(int i, int j, int& hintI, int& hintJ) const;
  float tipZ(int i, int j) const {
    int a = i, b = j;
    return tipZ(i, j, a, b);
  }

 private:
  static constexpr int kB = 8;
  static constexpr int kG = 4;  // blocks per group along a block row (gmax_)
  const FieldGrid& f_;
  int rc_ = 0;              // stencil half-size in cells
  std::vector<int> halfW_;  // per row offset dj + rc_: cells either side within the radius
  std::vector<float> h_;    // (2rc+1)², cutter height per offset, +inf outside the radius
  int bx_ = 0, by_ = 0;
  std::vector<float> bmax_;  // per block
  int gx_ = 0;
  std::vector<float> gmax_;  // per group of kG blocks along a block row: their highest z
  // winMax_: per block, the highest z of every block a footprint centred in it can reach.
  // ringMin_[k]: the lowest cutter height over footprint cells k or more cells out (Chebyshev).
  // Together they bound the search box: a cell k out cannot beat the best value b when
  // ringMin_[k] ≥ winMax − b, so only the cells within k − 1 are visited.
  std::vector<float> winMax_, ringMin_;
  // The field padded to whole blocks (kNone beyond it) and the stencil padded by a block on each
  // side (+inf), so a block row is always 8 lanes with no clipping.
  int pitch_ = 0, hw_ = 0;
  std::vector<float> zpad_, hpad_;
  float h(int di, int dj) const {
    return h_[size_t(di + rc_) + size_t(2 * rc_ + 1) * size_t(dj + rc_)];
  }
};

}  // namespace voxcam::relief
