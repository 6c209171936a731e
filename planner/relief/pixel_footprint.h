#pragma once
// Where each pixel lies on the part, decided here once for the heights, the fine grid, the part
// mesh and the CL points (INTERFACES.md "Relief conventions"). With pitches px = W/cols and
// pv = H/rows, column c covers x ∈ [c·px, (c+1)·px] and row r covers v ∈ [r·pv, (r+1)·pv], v
// measured from the image's top edge: on the flat Y = H − v, on the cylinder the arc length s = v
// at radius R (A = v/R). Heights are sampled at the pixel centres; the image, and so the part's
// relief, spans exactly x ∈ [0, W] and v ∈ [0, H]; beyond it the stock stays at the blank surface.

namespace voxcam::relief {

struct PixelFootprint {
  int cols = 0, rows = 0;
  double width = 0, height = 0;  // W, H: mm (H is the arc length on the cylinder)

  double pitchX() const { return width / cols; }
  double pitchV() const { return height / rows; }
  // Edges of column c (c = cols gives W exactly) and of row r (r = rows gives H exactly).
  double xEdge(int c) const { return width * c / cols; }
  double vEdge(int r) const { return height * r / rows; }
  double xCentre(int c) const { return (c + 0.5) * pitchX(); }
  double vCentre(int r) const { return (r + 0.5) * pitchV(); }
  // Flat: Y of a distance v down from the top edge (the top row's upper edge is Y = H).
  double flatY(double v) const { return height - v; }
  // Cylinder: the angle (rad) of arc length v on radius R, and the image's arc H/R.
  static double angle(double v, double R) { return v / R; }
  double arc(double R) const { return height / R; }
};

}  // namespace voxcam::relief
