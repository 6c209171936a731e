#pragma once
// The cylinder relief as the triangle mesh that `--part-out` writes, and the exact ball drop onto
// that same mesh (exact wrap). Why: CL points that are only gouge-free against the grid samples
// let the flat facets between samples (and the triangle edges over steep steps) poke into the
// ball, by up to the ball's sag over half a cell; verify compares against these facets.
//
// CylinderSurface: vertex (i, j) at x = xs[i], angle φ = phi[j] (rad, nondecreasing in [0, 2π),
// cyclic) and radius rho[i·m + j]; world position (x, −ρ sin φ, ρ cos φ) (the simulator looks a
// workpiece point up at R_x(−A)·P). Cell (i, j) spans vertices i..i+1, j..j+1 (j + 1 cyclic) and
// is split along the diagonal (i, j)–(i+1, j+1). A partial wrap's edges are two rows at one angle
// (0 and H/R): the blank's radius R and the image's edge row, a radial wall (zero height where the
// image's edge is white) so the relief spans exactly the image's arc (pixel_footprint.h).
//
// CylinderBallDrop: for a ball of radius r whose axis points at the cylinder's axis, the tip's
// distance from the axis at which the ball first touches the mesh (the highest of the vertex,
// edge and facet contacts, computed in closed form), and the penetration of a straight move of the
// ball centre (3D segment–triangle distance), used to refine moves between CL points.
#include <vector>

#include "core/math.h"
#include "core/mesh.h"
#include "planner/relief/field_grid.h"

namespace voxcam::relief {

struct CylinderSurface {
  double R = 0;
  std::vector<double> xs, phi;  // n + 1 columns, m angles
  std::vector<double> rho;      // (n + 1)·m, j fastest
  int cols() const { return int(xs.size()); }
  int rows() const { return int(phi.size()); }
  double at(int i, int j) const { return rho[size_t(i) * phi.size() + size_t(j)]; }
  double minRho = 0;
};

// The field (radius R + z over the image's arc [0, H/R], R over the rest of the turn, walls at the
// two edges), coarsened by a stride when it would exceed maxTriangles. Throws InputError as
// cylinderPartMesh.
CylinderSurface cylinderSurface(const FieldGrid& f, double R, size_t maxTriangles = 8'000'000);
// Closed mesh: the surface plus end caps fanned to the axis; a wall of zero height is left out
// (its two rows share the vertex), so no face has zero area.
Mesh cylinderSurfaceMesh(const CylinderSurface& s);

class CylinderBallDrop {
 public:
  CylinderBallDrop(CylinderSurface s, double ballRadius);
  const CylinderSurface& surface() const { return s_; }
  double radius() const { return r_; }
  // Tip distance from the axis for the tool at (x, A) (A in rad); the lowest mesh radius when
  // the ball reaches nothing.
  double tipRadius(double x, double A) const;
  // Depth (mm) by which the ball centre's straight move between poses (x, A, Z) a and b comes
  // closer than r to the mesh (≤ 0: clear). The move is taken as the chord between the two
  // centres (a joint-space move turning A bulges away from the axis, off the material).
  double penetration(const Vec3d& a, const Vec3d& b) const;

 private:
  CylinderSurface s_;
  double r_ = 0;
  double x0_ = 0, dx_ = 1;  // uniform columns
  double span_ = 0;         // angular reach of the ball (rad)
  // Cells (column range, cyclic row range) that a ball centred within the box may touch.
  void window(double xlo, double xhi, double alo, double ahi, int& i0, int& i1, int& j0,
              int& nj) const;
};

// Refines a pass of (x, s = R·A, Z) poses so that no move penetrates the mesh by more than tol:
// a move that does is split at its middle, the middle pose raised to the exact drop there (and
// never below the straight move). Keeps the first and last poses.
std::vector<Vec3d> refineCylinderPass(const std::vector<Vec3d>& pass, const CylinderBallDrop& d,
                                      double tol);

}  // namespace voxcam::relief
