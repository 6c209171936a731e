#include "planner/relief/cylinder_mesh.h"

#include <algorithm>
#include <cmath>

#include "core/errors.h"

namespace voxcam::relief {

namespace {

int strideFor(double cells, size_t maxTriangles) {
  return std::max(1, int(std::ceil(std::sqrt(cells * 2.2 / double(maxTriangles)))));
}

// --- closed-form contacts of a ball (radius r, centre (0, 0, c)) dropped along −z -------------

// Highest c at which the ball touches point p; −inf when out of reach.
inline double dropVertex(const Vec3d& p, double r2) {
  const double d2 = p.x() * p.x() + p.y() * p.y();
  return d2 <= r2 ? p.z() + std::sqrt(r2 - d2) : -kInf;
}

// Highest c at which the ball touches the inside of segment p0–p1 (its ends are vertices).
inline double dropEdge(const Vec3d& p0, const Vec3d& p1, double r2) {
  const Vec3d u = p1 - p0;
  const double uu = u.squaredNorm();
  const double lat = u.x() * u.x() + u.y() * u.y();
  if (!(lat > 1e-14 * uu)) return -kInf;  // along the drop: its ends decide
  const Vec3d a = -p0;                    // centre at c = 0 minus p0
  const double au = a.dot(u);
  const double A2 = lat / uu;
  const double B2 = a.z() - au * u.z() / uu;
  const double C2 = a.squaredNorm() - au * au / uu - r2;
  const double disc = B2 * B2 - A2 * C2;
  if (disc < 0) return -kInf;
  const double c = (-B2 + std::sqrt(disc)) / A2;
  const double t = (au + c * u.z()) / uu;
  return t >= 0 && t <= 1 ? c : -kInf;
}

inline double cross2(double ax, double ay, double bx, double by) { return ax * by - ay * bx; }

// Highest c at which the ball touches the inside of triangle p0 p1 p2 (facing +z or −z).
inline double dropFacet(const Vec3d& p0, const Vec3d& p1, const Vec3d& p2, double r) {
  Vec3d n = (p1 - p0).cross(p2 - p0);
  const double len = n.norm();
  if (!(len > 0)) return -kInf;
  n /= len;
  if (n.z() < 0) n = -n;
  if (!(n.z() > 1e-9)) return -kInf;
  const double c = (r + n.dot(p0)) / n.z();
  const double qx = -r * n.x(), qy = -r * n.y();  // contact point, laterally
  const double d0 = cross2(p1.x() - p0.x(), p1.y() - p0.y(), qx - p0.x(), qy - p0.y());
  const double d1 = cross2(p2.x() - p1.x(), p2.y() - p1.y(), qx - p1.x(), qy - p1.y());
  const double d2 = cross2(p0.x() - p2.x(), p0.y() - p2.y(), qx - p2.x(), qy - p2.y());
  const bool in = (d0 >= 0 && d1 >= 0 && d2 >= 0) || (d0 <= 0 && d1 <= 0 && d2 <= 0);
  return in ? c : -kInf;
}

// --- distances (Ericson, Real-Time Collision Detection, 5.1.5 and 5.1.9) -----------------------

Vec3d closestOnTriangle(const Vec3d& p, const Vec3d& a, const Vec3d& b, const Vec3d& c) {
  const Vec3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vec3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
  const Vec3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  const double den = 1 / (va + vb + vc);
  return a + ab * (vb * den) + ac * (vc * den);
}

double segSegDist2(const Vec3d& p1, const Vec3d& q1, const Vec3d& p2, const Vec3d& q2) {
  const Vec3d d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s = 0, t = 0;
  const double eps = 1e-18;
  if (a <= eps && e <= eps) return r.squaredNorm();
  if (a <= eps) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= eps) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), den = a * e - b * b;
      s = den > 0 ? std::clamp((b * f - c * e) / den, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0) {
        t = 0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1) {
        t = 1;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return (p1 + d1 * s - (p2 + d2 * t)).squaredNorm();
}

bool segmentHitsTriangle(const Vec3d& p, const Vec3d& q, const Vec3d& a, const Vec3d& b,
                         const Vec3d& c) {
  const Vec3d n = (b - a).cross(c - a);
  const double dp = n.dot(p - a), dq = n.dot(q - a);
  if ((dp > 0 && dq > 0) || (dp < 0 && dq < 0) || dp == dq) return false;
  const Vec3d x = p + (q - p) * (dp / (dp - dq));
  const double s0 = n.dot((b - a).cross(x - a)), s1 = n.dot((c - b).cross(x - b)),
               s2 = n.dot((a - c).cross(x - c));
  return (s0 >= 0 && s1 >= 0 && s2 >= 0) || (s0 <= 0 && s1 <= 0 && s2 <= 0);
}

double segTriDist2(const Vec3d& p, const Vec3d& q, const Vec3d& a, const Vec3d& b, const Vec3d& c) {
  if ((b - a).cross(c - a).squaredNorm() == 0) {  // a wall cell of zero height: its edges
    return std::min({segSegDist2(p, q, a, b), segSegDist2(p, q, b, c), segSegDist2(p, q, c, a)});
  }
  if (segmentHitsTriangle(p, q, a, b, c)) return 0;
  double d = (p - closestOnTriangle(p, a, b, c)).squaredNorm();
  d = std::min(d, (q - closestOnTriangle(q, a, b, c)).squaredNorm());
  d = std::min(d, segSegDist2(p, q, a, b));
  d = std::min(d, segSegDist2(p, q, b, c));
  d = std::min(d, segSegDist2(p, q, c, a));
  return d;
}

}  // namespace

CylinderSurface cylinderSurface(const FieldGrid& f, double R, size_t maxTriangles) {
  if (!(R + f.minZ() > 0)) throw InputError("relief deeper than the cylinder radius", "--depth");
  const int st = strideFor(double(f.nx) * (2 * kPi * R / f.sv), maxTriangles);
  const int n = std::max(1, (f.nx - 1) / st);
  // Rows: the image samples (every st-th, and its last row), then the rest of the turn at the same
  // step. A partial wrap's edges are radial walls (pixel_footprint.h: the image spans exactly its
  // arc): at A = 0 and A = H/R the blank's radius R and the image's edge row share the angle.
  struct Row {
    double s;  // arc length at R
    bool onImage;
  };
  std::vector<Row> rows;
  const double ds = f.sv * st, turn = 2 * kPi * R;
  if (f.periodicV) {
    for (int j = 0; j < f.nv; j += st) rows.push_back({f.v(j), true});
  } else {
    const double imageEnd = f.vEnd();
    rows.push_back({f.v0, false});
    for (int j = 0; j < f.nv - 1; j += st) rows.push_back({f.v(j), true});
    rows.push_back({imageEnd, true});
    rows.push_back({imageEnd, false});
    const int rest = int(std::ceil((f.v0 + turn - imageEnd) / ds - 1e-9));
    for (int k = 1; k < rest; ++k)
      rows.push_back({imageEnd + (f.v0 + turn - imageEnd) * k / rest, false});
  }
  const int m = int(rows.size());
  if (m < 3) throw InputError("cylinder part needs at least 3 segments", "--part-out");
  CylinderSurface out;
  out.R = R;
  out.xs.resize(size_t(n) + 1);
  out.phi.resize(size_t(m));
  out.rho.resize(size_t(n + 1) * size_t(m));
  for (int j = 0; j < m; ++j) out.phi[size_t(j)] = rows[size_t(j)].s / R;
  out.minRho = kInf;
  for (int i = 0; i <= n; ++i) {
    const double x = f.x0 + (f.xEnd() - f.x0) * i / n;  // uniform (CylinderBallDrop::window)
    out.xs[size_t(i)] = x;
    for (int j = 0; j < m; ++j) {
      const Row& row = rows[size_t(j)];
      const double rho = R + (row.onImage ? f.sample(x, row.s) : 0.0);
      out.rho[size_t(i) * size_t(m) + size_t(j)] = rho;
      out.minRho = std::min(out.minRho, rho);
    }
  }
  return out;
}

Mesh cylinderSurfaceMesh(const CylinderSurface& cs) {
  const int n = cs.cols() - 1, m = cs.rows();
  auto phi = [&](int j) { return cs.phi[size_t(((j % m) + m) % m)]; };
  // A wall (two rows at one angle) whose two radii agree is one vertex: no zero-area wall faces.
  // "Agree" to a millionth of R: below that the STL's float coordinates (~6e-8·R apart) could make
  // the wall's faces collinear.
  const double merge = 1e-6 * std::max(1.0, cs.R);
  Mesh out;
  out.vertices.reserve(size_t(n + 1) * size_t(m) + 2);
  std::vector<int> id(size_t(n + 1) * size_t(m));
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j < m; ++j) {
      const double rho = cs.at(i, j), a = cs.phi[size_t(j)];
      if (j > 0 && a == cs.phi[size_t(j) - 1] && std::abs(rho - cs.at(i, j - 1)) <= merge) {
        id[size_t(i) * size_t(m) + size_t(j)] = id[size_t(i) * size_t(m) + size_t(j) - 1];
        continue;
      }
      id[size_t(i) * size_t(m) + size_t(j)] = int(out.vertices.size());
      out.vertices.emplace_back(cs.xs[size_t(i)], -rho * std::sin(a), rho * std::cos(a));
    }
  auto v = [&](int i, int j) { return id[size_t(i) * size_t(m) + size_t(((j % m) + m) % m)]; };
  auto tri = [&](int a, int b, int c) {
    if (a != b && b != c && a != c) out.triangles.emplace_back(a, b, c);
  };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      tri(v(i, j), v(i, j + 1), v(i + 1, j + 1));
      tri(v(i, j), v(i + 1, j + 1), v(i + 1, j));
    }
  // End caps fanned to the axis. A wall's two rim vertices lie on one ray from the centre, so the
  // fan skips that rim edge and reaches the neighbouring rim edges through the wall's inner vertex:
  // for a rim edge (a, b), with a⁻, b⁻ the inner vertices of their rays (themselves off a wall),
  // the triangles (c, b⁻, a⁻), (a⁻, b, a) and (a⁻, b⁻, b) cover the cap between the two rays.
  auto cap = [&](int i, bool front) {
    const int c = int(out.vertices.size());
    out.vertices.emplace_back(cs.xs[size_t(i)], 0, 0);
    std::vector<int> rim;
    std::vector<double> ang, rad;
    for (int j = 0; j < m; ++j) {
      if (!rim.empty() && rim.back() == v(i, j)) continue;
      rim.push_back(v(i, j));
      ang.push_back(phi(j));
      rad.push_back(cs.at(i, j));
    }
    const int k = int(rim.size());
    auto inner = [&](int q) {  // the rim vertex of q's ray nearer the axis
      const int p = (q + k - 1) % k, s = (q + 1) % k;
      if (ang[size_t(p)] == ang[size_t(q)] && rad[size_t(p)] < rad[size_t(q)])
        return rim[size_t(p)];
      if (ang[size_t(s)] == ang[size_t(q)] && rad[size_t(s)] < rad[size_t(q)])
        return rim[size_t(s)];
      return rim[size_t(q)];
    };
    auto face = [&](int a, int b, int d) { front ? tri(a, b, d) : tri(a, d, b); };
    for (int q = 0; q < k; ++q) {
      const int r = (q + 1) % k;
      if (ang[size_t(q)] == ang[size_t(r)]) continue;  // a wall: on one ray
      const int a = rim[size_t(q)], b = rim[size_t(r)], ai = inner(q), bi = inner(r);
      face(c, bi, ai);
      face(ai, b, a);
      face(ai, bi, b);
    }
  };
  cap(0, true);
  cap(n, false);
  return out;
}

CylinderBallDrop::CylinderBallDrop(CylinderSurface s, double r) : s_(std::move(s)), r_(r) {
  if (s_.cols() < 2 || s_.rows() < 3) throw InternalError("CylinderBallDrop: empty surface");
  x0_ = s_.xs.front();
  dx_ = (s_.xs.back() - x0_) / (s_.cols() - 1);
  span_ = s_.minRho > r_ ? std::asin(r_ / s_.minRho) : kPi;
}

void CylinderBallDrop::window(double xlo, double xhi, double alo, double ahi, int& i0, int& i1,
                              int& j0, int& nj) const {
  const int n = s_.cols() - 1, m = s_.rows();
  i0 = std::max(0, int(std::floor((xlo - x0_) / dx_)) - 1);
  i1 = std::min(n - 1, int(std::floor((xhi - x0_) / dx_)) + 1);  // last cell
  if (ahi - alo + 2 * span_ >= 2 * kPi - 1e-9) {
    j0 = 0;
    nj = m;
    return;
  }
  auto rowBelow = [&](double a) {  // the row at or below angle a (cyclic)
    const double t = a - 2 * kPi * std::floor(a / (2 * kPi));
    const auto it = std::upper_bound(s_.phi.begin(), s_.phi.end(), t);
    const int j = int(it - s_.phi.begin()) - 1;
    const int turns = int(std::floor(a / (2 * kPi)));
    return j + turns * m;  // unwrapped index
  };
  const int ja = rowBelow(alo - span_), jb = rowBelow(ahi + span_);
  j0 = ja;
  nj = std::min(m, jb - ja + 1);  // cells ja..jb (each to the next row)
}

double CylinderBallDrop::tipRadius(double x, double A) const {
  int i0, i1, j0, nj;
  window(x - r_, x + r_, A, A, i0, i1, j0, nj);
  const int m = s_.rows();
  const int nc = i1 - i0 + 2, nr = nj + 1;  // vertices
  if (i1 < i0) return s_.minRho;
  thread_local std::vector<Vec3d> P;
  P.resize(size_t(nc) * size_t(nr));
  const double r2 = r_ * r_;
  double best = -kInf;
  for (int b = 0; b < nr; ++b) {
    const int jj = (((j0 + b) % m) + m) % m;
    const double d = s_.phi[size_t(jj)] - A, sn = std::sin(d), cs = std::cos(d);
    for (int a = 0; a < nc; ++a) {
      const double rho = s_.at(i0 + a, jj);
      Vec3d& p = P[size_t(b) * size_t(nc) + size_t(a)];
      p = Vec3d(s_.xs[size_t(i0 + a)] - x, -rho * sn, rho * cs);
      best = std::max(best, dropVertex(p, r2));
    }
  }
  for (int b = 0; b + 1 < nr; ++b)
    for (int a = 0; a + 1 < nc; ++a) {
      const Vec3d& p00 = P[size_t(b) * size_t(nc) + size_t(a)];
      const Vec3d& p10 = P[size_t(b) * size_t(nc) + size_t(a + 1)];
      const Vec3d& p01 = P[size_t(b + 1) * size_t(nc) + size_t(a)];
      const Vec3d& p11 = P[size_t(b + 1) * size_t(nc) + size_t(a + 1)];
      // No contact inside the cell can put the centre above its highest corner + r, nor reach it
      // from outside its lateral box.
      const double top = std::max(std::max(p00.z(), p10.z()), std::max(p01.z(), p11.z()));
      if (!(top + r_ > best)) continue;
      const double lx = std::max({0.0, std::min(p00.x(), p01.x()), -std::max(p10.x(), p11.x())});
      const double ylo = std::min(std::min(p00.y(), p10.y()), std::min(p01.y(), p11.y()));
      const double yhi = std::max(std::max(p00.y(), p10.y()), std::max(p01.y(), p11.y()));
      const double ly = std::max({0.0, ylo, -yhi});
      if (lx * lx + ly * ly > r2) continue;
      best = std::max(best, dropEdge(p00, p10, r2));
      best = std::max(best, dropEdge(p00, p01, r2));
      best = std::max(best, dropEdge(p00, p11, r2));
      best = std::max(best, dropEdge(p10, p11, r2));
      best = std::max(best, dropEdge(p01, p11, r2));
      best = std::max(best, dropFacet(p00, p01, p11, r_));
      best = std::max(best, dropFacet(p00, p11, p10, r_));
    }
  return std::isfinite(best) ? best - r_ : s_.minRho;
}

double CylinderBallDrop::penetration(const Vec3d& a, const Vec3d& b) const {
  const double R = s_.R;
  const double Aa = a.y() / R, Ab = b.y() / R, Am = 0.5 * (Aa + Ab);
  // Centres in the frame turned by Am.
  auto centre = [&](const Vec3d& q, double A) {
    const double c = q.z() + r_, d = A - Am;
    return Vec3d(q.x(), -c * std::sin(d), c * std::cos(d));
  };
  const Vec3d ca = centre(a, Aa), cb = centre(b, Ab);
  int i0, i1, j0, nj;
  window(std::min(a.x(), b.x()) - r_, std::max(a.x(), b.x()) + r_, std::min(Aa, Ab),
         std::max(Aa, Ab), i0, i1, j0, nj);
  if (i1 < i0) return -kInf;
  const int m = s_.rows();
  const int nc = i1 - i0 + 2, nr = nj + 1;
  thread_local std::vector<Vec3d> P;
  P.resize(size_t(nc) * size_t(nr));
  for (int bb = 0; bb < nr; ++bb) {
    const int jj = (((j0 + bb) % m) + m) % m;
    const double d = s_.phi[size_t(jj)] - Am, sn = std::sin(d), cs = std::cos(d);
    for (int aa = 0; aa < nc; ++aa) {
      const double rho = s_.at(i0 + aa, jj);
      P[size_t(bb) * size_t(nc) + size_t(aa)] = Vec3d(s_.xs[size_t(i0 + aa)], -rho * sn, rho * cs);
    }
  }
  const Vec3d lo = (ca.cwiseMin(cb).array() - r_).matrix();
  const Vec3d hi = (ca.cwiseMax(cb).array() + r_).matrix();
  double best2 = kInf;
  for (int bb = 0; bb + 1 < nr; ++bb)
    for (int aa = 0; aa + 1 < nc; ++aa) {
      const Vec3d& p00 = P[size_t(bb) * size_t(nc) + size_t(aa)];
      const Vec3d& p10 = P[size_t(bb) * size_t(nc) + size_t(aa + 1)];
      const Vec3d& p01 = P[size_t(bb + 1) * size_t(nc) + size_t(aa)];
      const Vec3d& p11 = P[size_t(bb + 1) * size_t(nc) + size_t(aa + 1)];
      const Vec3d clo = p00.cwiseMin(p10).cwiseMin(p01).cwiseMin(p11);
      const Vec3d chi = p00.cwiseMax(p10).cwiseMax(p01).cwiseMax(p11);
      if ((clo.array() > hi.array()).any() || (chi.array() < lo.array()).any()) continue;
      best2 = std::min(best2, segTriDist2(ca, cb, p00, p01, p11));
      best2 = std::min(best2, segTriDist2(ca, cb, p00, p11, p10));
    }
  return std::isfinite(best2) ? r_ - std::sqrt(best2) : -kInf;
}

namespace {

void refine(const Vec3d& a, const Vec3d& b, const CylinderBallDrop& d, double tol, int depth,
            std::vector<Vec3d>& out) {
  if (depth < 24 && d.penetration(a, b) > tol) {
    Vec3d m = 0.5 * (a + b);
    m.z() = std::max(m.z(), d.tipRadius(m.x(), m.y() / d.surface().R));
    refine(a, m, d, tol, depth + 1, out);
    refine(m, b, d, tol, depth + 1, out);
    return;
  }
  out.push_back(b);
}

}  // namespace

std::vector<Vec3d> refineCylinderPass(const std::vector<Vec3d>& pass, const CylinderBallDrop& d,
                                      double tol) {
  if (pass.size() < 2) return pass;
  std::vector<Vec3d> out;
  out.reserve(pass.size() + pass.size() / 4);
  out.push_back(pass.front());
  for (size_t k = 0; k + 1 < pass.size(); ++k) refine(pass[k], pass[k + 1], d, tol, 0, out);
  return out;
}

}  // namespace voxcam::relief
