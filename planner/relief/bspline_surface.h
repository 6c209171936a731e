#pragma once
// The relief's reference surface (paper section III.B, step 5): a uniform bicubic B-spline
// z = S(u, v) over [0, W] × [0, H] (u = x, v = y in mm, so S(u, v) = (u, v, f(u, v))), fitted by
// least squares to the pixel heights. The tensor-product fit is solved separably (banded LDLᵀ),
// C = (BvᵀBv + λDᵀD)⁻¹ Bvᵀ Z Bu (BuᵀBu + λDᵀD)⁻¹, with a small second-difference penalty λ that
// keeps it defined when there are more control points than pixels and leaves linear ramps exact.
// Derivatives Su, Sv, Suu, Suv, Svv and the normal curvature of section III.B.
#include <vector>

#include "core/math.h"
#include "planner/relief/heights.h"

namespace voxcam::relief {

class BSplineSurface {
 public:
  struct Derivatives {
    Vec3d S, Su, Sv, Suu, Suv, Svv;
    Vec3d normal() const { return Su.cross(Sv).normalized(); }  // upward
  };

  BSplineSurface() = default;
  // nu, nv: control points per axis (≥ 4; 0 = one per pixel column/row, at least 4). lambda: the
  // penalty weight relative to the data term. Throws UsageError for nu or nv in 1..3.
  static BSplineSurface fit(const ReliefGrid& g, int nu = 0, int nv = 0, double lambda = 1e-4);

  double z(double x, double y) const;
  Derivatives derivatives(double x, double y) const;
  // Normal curvature in the parameter direction (du, dv) (section III.B):
  // κ = (L du² + 2M du dv + N dv²) / (E du² + 2F du dv + G dv²), L = Suu·n etc.; < 0 on a dome.
  double normalCurvature(double x, double y, double du, double dv) const;
  // f at xs × ys (row-major, ys outer), evaluated separably.
  std::vector<float> sample(const std::vector<double>& xs, const std::vector<double>& ys) const;

  int nu() const { return nu_; }
  int nv() const { return nv_; }
  double width() const { return w_; }
  double height() const { return h_; }
  double control(int i, int j) const { return c_[size_t(i) + size_t(nu_) * size_t(j)]; }

 private:
  int nu_ = 0, nv_ = 0;
  double w_ = 0, h_ = 0;
  std::vector<double> c_;  // nv rows of nu, u fastest
};

// Uniform cubic B-spline basis on n control points over [0, len]: the first of the four control
// points and their weights (d = 0 value, 1 first, 2 second derivative) at t.
int bsplineBasis(int n, double len, double t, double w[4], int d = 0);

}  // namespace voxcam::relief
