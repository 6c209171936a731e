#include "planner/mesh_drop.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/errors.h"

namespace voxcam::planner {

namespace {

// Plan-view barycentric inside test (the triangle is not vertical), with a relative slack so a
// contact exactly on an edge is not lost between facet and edge (the edge catches it anyway).
bool insideXy(const Vec3d& a, const Vec3d& b, const Vec3d& c, double px, double py) {
  const double d = (b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y());
  if (d == 0) return false;
  const double u = ((b.x() - px) * (c.y() - py) - (c.x() - px) * (b.y() - py)) / d;
  const double v = ((c.x() - px) * (a.y() - py) - (a.x() - px) * (c.y() - py)) / d;
  const double w = 1 - u - v;
  constexpr double kEps = -1e-12;
  return u >= kEps && v >= kEps && w >= kEps;
}

// Ball of radius R, centre over (x, y): highest centre z touching segment a-b, or -inf.
double ballEdge(const Vec3d& a, const Vec3d& b, double x, double y, double R) {
  const double ex = b.x() - a.x(), ey = b.y() - a.y(), ez = b.z() - a.z();
  const double l2 = ex * ex + ey * ey;
  if (l2 < 1e-24) return -kInf;  // vertical edge: its upper corner is the contact
  const double l = std::sqrt(l2);
  const double ux = ex / l, uy = ey / l;
  const double wx = x - a.x(), wy = y - a.y();
  const double d = ux * wy - uy * wx;  // plan distance from the edge's line
  if (std::abs(d) >= R) return -kInf;
  const double rr = std::sqrt(R * R - d * d);  // the ball's section in the edge's vertical plane
  const double m = ez / l;                     // slope along the edge
  const double k = std::sqrt(1 + m * m);
  const double tc = ux * wx + uy * wy;
  const double t = tc + rr * m / k;  // foot of the contact on the edge
  if (t < 0 || t > l) return -kInf;
  return a.z() + m * tc + rr * k;
}

// Flat disc of radius R, centre (x, y): highest z where segment a-b crosses the disc's rim.
double flatEdge(const Vec3d& a, const Vec3d& b, double x, double y, double R) {
  const double ex = b.x() - a.x(), ey = b.y() - a.y();
  const double wx = a.x() - x, wy = a.y() - y;
  const double A = ex * ex + ey * ey;
  if (A < 1e-24) return -kInf;
  const double B = 2 * (ex * wx + ey * wy), C = wx * wx + wy * wy - R * R;
  const double disc = B * B - 4 * A * C;
  if (disc < 0) return -kInf;
  const double s = std::sqrt(disc);
  double best = -kInf;
  for (const double t : {(-B - s) / (2 * A), (-B + s) / (2 * A)})
    if (t >= 0 && t <= 1) best = std::max(best, a.z() + t * (b.z() - a.z()));
  return best;
}

// Squared distance from p to triangle abc (Ericson, Real-Time Collision Detection 5.1.5): no
// square root, so it is a cheap exact test of whether a ball meets the triangle at all.
double pointTriangleDist2(const Vec3d& p, const Vec3d& a, const Vec3d& b, const Vec3d& c) {
  const Vec3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return ap.squaredNorm();
  const Vec3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return bp.squaredNorm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return (ap - (d1 / (d1 - d3)) * ab).squaredNorm();
  const Vec3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return cp.squaredNorm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return (ap - (d2 / (d2 - d6)) * ac).squaredNorm();
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return (bp - ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b)).squaredNorm();
  const double denom = 1.0 / (va + vb + vc);
  return (ap - ab * (vb * denom) - ac * (vc * denom)).squaredNorm();
}

}  // namespace

bool MeshDrop::supports(const Cutter& c) {
  return c.kind() == CutterKind::Ball || c.kind() == CutterKind::Flat;
}

MeshDrop::MeshDrop(const Mesh& mesh, const Cutter& cutter) {
  if (!supports(cutter))
    throw InputError("exact mesh drop needs a ball or flat end mill, not " + cutter.describe(),
                     "planner");
  ball_ = cutter.kind() == CutterKind::Ball;
  radius_ = cutter.radius();
  Aabb box = mesh.bounds();
  if (box.empty()) throw InputError("exact mesh drop on an empty mesh", "planner");
  tris_.reserve(mesh.size());
  double edgeSum = 0;
  for (size_t f = 0; f < mesh.size(); ++f) {
    Tri t;
    t.a = mesh.corner(f, 0), t.b = mesh.corner(f, 1), t.c = mesh.corner(f, 2);
    Vec3d n = (t.b - t.a).cross(t.c - t.a);
    const double len = n.norm();
    if (!(len > 0)) continue;
    n /= len;
    // A closed part is first touched from above on faces that look up, or on their edges and
    // corners; faces looking down are reached only through material.
    if (n.z() < -1e-9) continue;
    t.n = n.z() > 1e-12 ? n : Vec3d::Zero();
    t.x0 = std::min({t.a.x(), t.b.x(), t.c.x()}), t.x1 = std::max({t.a.x(), t.b.x(), t.c.x()});
    t.y0 = std::min({t.a.y(), t.b.y(), t.c.y()}), t.y1 = std::max({t.a.y(), t.b.y(), t.c.y()});
    t.zmax = std::max({t.a.z(), t.b.z(), t.c.z()});
    edgeSum += (t.x1 - t.x0) + (t.y1 - t.y0);
    tris_.push_back(t);
  }
  // Buckets about the size of a triangle and no smaller than a tenth of the cutter: a query
  // visits (2R / bucket + 1)² buckets, a triangle sits in a few.
  const double typical = tris_.empty() ? 1.0 : edgeSum / (2.0 * double(tris_.size()));
  bucket_ = std::max({typical, 0.1 * radius_, 1e-3});
  origin_ = Vec2d(box.min.x(), box.min.y());
  nbx_ = std::max(1, int(std::ceil((box.max.x() - box.min.x()) / bucket_)) + 1);
  nby_ = std::max(1, int(std::ceil((box.max.y() - box.min.y()) / bucket_)) + 1);
  auto bi = [&](double x) {
    return std::clamp(int(std::floor((x - origin_.x()) / bucket_)), 0, nbx_ - 1);
  };
  auto bj = [&](double y) {
    return std::clamp(int(std::floor((y - origin_.y()) / bucket_)), 0, nby_ - 1);
  };
  start_.assign(size_t(nbx_) * nby_ + 1, 0);
  for (const Tri& t : tris_)
    for (int j = bj(t.y0); j <= bj(t.y1); ++j)
      for (int i = bi(t.x0); i <= bi(t.x1); ++i) ++start_[size_t(i) + size_t(nbx_) * j + 1];
  for (size_t k = 1; k < start_.size(); ++k) start_[k] += start_[k - 1];
  items_.resize(size_t(start_.back()));
  std::vector<int> fill(start_.begin(), start_.end() - 1);
  for (int f = 0; f < int(tris_.size()); ++f) {
    const Tri& t = tris_[size_t(f)];
    for (int j = bj(t.y0); j <= bj(t.y1); ++j)
      for (int i = bi(t.x0); i <= bi(t.x1); ++i) {
        items_[size_t(fill[size_t(i) + size_t(nbx_) * j]++)] = f;
      }
  }
  // Highest first: a query stops in a bucket at the first triangle the cutter clears.
  parallelFor(
      int64_t(nbx_) * nby_,
      [&](int64_t b) {
        std::sort(items_.begin() + start_[size_t(b)], items_.begin() + start_[size_t(b) + 1],
                  [&](int p, int q) { return tris_[size_t(p)].zmax > tris_[size_t(q)].zmax; });
      },
      4096);
  // The tops beside the lists, so the pruning tests read contiguous memory, not the triangles.
  itemTop_.resize(items_.size());
  for (size_t k = 0; k < items_.size(); ++k) itemTop_[k] = tris_[size_t(items_[k])].zmax;
  bucketTop_.assign(size_t(nbx_) * nby_, -kInf);
  for (size_t b = 0; b + 1 < start_.size(); ++b)
    if (start_[b] < start_[b + 1]) bucketTop_[b] = itemTop_[size_t(start_[b])];
}

double MeshDrop::triDrop(const Tri& t, double x, double y, double best) const {
  const double R = radius_;
  const Vec3d* v[3] = {&t.a, &t.b, &t.c};
  if (ball_) {
    // Centre heights; the tip is R lower (best is returned untouched when nothing is higher).
    double zc = -kInf;
    for (int k = 0; k < 3; ++k) {
      const double dx = x - v[k]->x(), dy = y - v[k]->y(), d2 = dx * dx + dy * dy;
      if (d2 < R * R) zc = std::max(zc, v[k]->z() + std::sqrt(R * R - d2));
    }
    for (int k = 0; k < 3; ++k) zc = std::max(zc, ballEdge(*v[k], *v[(k + 1) % 3], x, y, R));
    if (t.n.z() > 0) {
      const Vec3d& n = t.n;
      const double z = t.a.z() + (R - n.x() * (x - t.a.x()) - n.y() * (y - t.a.y())) / n.z();
      if (z > zc && insideXy(t.a, t.b, t.c, x - R * n.x(), y - R * n.y())) zc = z;
    }
    return std::max(best, zc - R);
  }
  double z = best;
  for (int k = 0; k < 3; ++k) {
    const double dx = x - v[k]->x(), dy = y - v[k]->y();
    if (dx * dx + dy * dy <= R * R) z = std::max(z, v[k]->z());
  }
  for (int k = 0; k < 3; ++k) z = std::max(z, flatEdge(*v[k], *v[(k + 1) % 3], x, y, R));
  if (t.n.z() > 0) {
    // The plane's highest point over the disc lies on its rim, uphill from the centre.
    const double gx = -t.n.x() / t.n.z(), gy = -t.n.y() / t.n.z(), g = std::hypot(gx, gy);
    const double px = g > 0 ? x + R * gx / g : x, py = g > 0 ? y + R * gy / g : y;
    const double zp = t.a.z() + gx * (px - t.a.x()) + gy * (py - t.a.y());
    if (zp > z && insideXy(t.a, t.b, t.c, px, py)) z = zp;
  }
  return z;
}

double MeshDrop::planeDrop(const Tri& t, double x, double y) const {
  const Vec3d& n = t.n;
  const double zp = t.a.z() - (n.x() * (x - t.a.x()) + n.y() * (y - t.a.y())) / n.z();
  if (ball_) return zp + radius_ / n.z() - radius_;  // the centre R from the plane
  return zp + radius_ * std::sqrt(n.x() * n.x() + n.y() * n.y()) / n.z();  // the rim uphill
}

bool MeshDrop::below(double top, double tip, double d2) const {
  // top <= tip + h(d), h(d) = R − √(R² − d²) for the ball and 0 for the flat: no sqrt needed.
  if (!ball_) return top <= tip;
  const double u = tip + radius_ - top;  // how far the centre is above `top`
  return u >= 0 && radius_ * radius_ - d2 <= u * u;
}

double MeshDrop::dropZ(double x, double y, double atLeast) const {
  const double R = radius_, R2 = R * R;
  const int ci0 = std::max(int(std::floor((x - R - origin_.x()) / bucket_)), 0);
  const int ci1 = std::min(int(std::floor((x + R - origin_.x()) / bucket_)), nbx_ - 1);
  const int cj0 = std::max(int(std::floor((y - R - origin_.y()) / bucket_)), 0);
  const int cj1 = std::min(int(std::floor((y + R - origin_.y()) / bucket_)), nby_ - 1);
  double best = atLeast;
  for (int j = cj0; j <= cj1; ++j) {
    const double by0 = origin_.y() + j * bucket_;
    const double bdy = std::max({by0 - y, 0.0, y - by0 - bucket_});
    for (int i = ci0; i <= ci1; ++i) {
      const size_t b = size_t(i) + size_t(nbx_) * j;
      // The bucket's square is no nearer than this to the axis: where the cutter clears its
      // highest corner there, it clears all its triangles (items are sorted highest first).
      const double bx0 = origin_.x() + i * bucket_;
      const double bdx = std::max({bx0 - x, 0.0, x - bx0 - bucket_});
      const double bd2 = bdx * bdx + bdy * bdy;
      if (bd2 > R2 || below(bucketTop_[b], best, bd2)) continue;
      for (int k = start_[b]; k < start_[b + 1]; ++k) {
        if (below(itemTop_[size_t(k)], best, bd2)) break;
        const Tri& t = tris_[size_t(items_[size_t(k)])];
        // A triangle in several buckets may be met again: it is then no longer above the
        // cutter (best already holds its drop) and costs only the tests below. A triangle that
        // lifts the tip has a point above the cutter, in a bucket whose test keeps it.
        const double dx = std::max({t.x0 - x, 0.0, x - t.x1});
        const double dy = std::max({t.y0 - y, 0.0, y - t.y1});
        const double d2 = dx * dx + dy * dy;
        if (d2 > R2 || below(t.zmax, best, d2)) continue;
        // The drop on the triangle's whole plane bounds the drop on the triangle.
        if (t.n.z() > 0.05 && planeDrop(t, x, y) <= best) continue;
        // A ball lifts above `best` only on a triangle that meets the region above its lower
        // half; a triangle wholly below the centre does that only by meeting the ball itself.
        // On a convex patch every facet's plane passes the plane test, this one rejects all but
        // the few the ball really touches.
        if (ball_ && t.zmax < best + R &&
            pointTriangleDist2(Vec3d(x, y, best + R), t.a, t.b, t.c) >= R2)
          continue;
        best = triDrop(t, x, y, best);
      }
    }
  }
  return best;
}

std::vector<uint8_t> sharpCells(const HeightMap& top, double tol, double ballRadius) {
  std::vector<uint8_t> out(size_t(top.nx) * top.ny, 0);
  const double s = top.spacing;
  parallelFor(
      top.ny,
      [&](int64_t jj) {
        const int j = int(jj);
        for (int i = 0; i < top.nx; ++i) {
          const float z = top.at(i, j);
          bool sharp = false, steep = false;
          for (int dj = -1; dj <= 1 && !sharp; ++dj)
            for (int di = -1; di <= 1 && !sharp; ++di) {
              const int a = i + di, b = j + dj;
              if (a < 0 || b < 0 || a >= top.nx || b >= top.ny) continue;
              const float n = top.at(a, b);
              if (std::isnan(n) != std::isnan(z))
                sharp = true;  // silhouette
              else if (!std::isnan(n) && std::abs(n - z) > s * std::max(std::abs(di), std::abs(dj)))
                steep = true;  // steeper than 45° (35° on a diagonal)
            }
          // Second differences along the four directions (NaN where a sample is missing) and the
          // most convex bend per unit length² among them.
          double minCurv = 0;  // ≤ 0: most negative z'' (convex) seen at this cell
          if (!sharp && !std::isnan(z))
            for (const auto& dir :
                 {std::pair{1, 0}, std::pair{0, 1}, std::pair{1, 1}, std::pair{1, -1}}) {
              // Plain ints, not a structured binding: clang 14 (the fuzz build) cannot capture
              // structured bindings in the lambda below.
              const int di = dir.first, dj = dir.second;
              // Second difference at i + k·d; NaN where a sample is missing.
              auto d2 = [&](int k) -> double {
                const int a0 = i + (k - 1) * di, b0 = j + (k - 1) * dj, a1 = i + (k + 1) * di,
                          b1 = j + (k + 1) * dj;
                if (std::min(a0, a1) < 0 || std::max(a0, a1) >= top.nx || std::min(b0, b1) < 0 ||
                    std::max(b0, b1) >= top.ny)
                  return std::numeric_limits<double>::quiet_NaN();
                return double(top.at(a0, b0)) + top.at(a1, b1) -
                       2.0 * top.at(i + k * di, j + k * dj);
              };
              const double here = d2(0);
              if (std::isnan(here)) continue;
              minCurv = std::min(minCurv, here / (s * s * (di * di + dj * dj)));
              // A convex kink between rays k and k + 1 shows at both as a second difference of at
              // least the height it rises above them, on top of the smooth curvature that rays two
              // away carry too (the smaller of the two: the other may see a second kink). Smooth
              // bending alone (∝ s²) and concave creases (the cutter rests beside them) are left to
              // the height map.
              const double l = d2(-2), r = d2(2);
              double bg = 0;
              if (!std::isnan(l) && !std::isnan(r))
                bg = std::abs(l) < std::abs(r) ? l : r;
              else if (!std::isnan(l) || !std::isnan(r))
                bg = std::isnan(l) ? r : l;
              if (here - std::min(bg, 0.0) < -tol) sharp = true;
            }
          if (!sharp && steep && !std::isnan(z) && ballRadius > 0) {
            // A steep but smooth stretch under a ball: the map drop misses the contact by the gap
            // between ball and surface at the nearest ray, ≤ (s²/4)·(gap's largest second
            // derivative) for a contact at most s/√2 from a ray: the ball's lower surface bends
            // by (1 + m²)^{3/2}/R along the slope m, a convex surface adds its own bend. Where that
            // stays within tol the map's own bound holds and the cell is not sharp.
            auto at = [&](int a, int b) {
              a = std::clamp(a, 0, top.nx - 1), b = std::clamp(b, 0, top.ny - 1);
              const float v = top.at(a, b);
              return std::isnan(v) ? double(z) : double(v);
            };
            double m2 = 0;  // slope², the largest of the central gradient and every secant
            const double gx = (at(i + 1, j) - at(i - 1, j)) / (2 * s);
            const double gy = (at(i, j + 1) - at(i, j - 1)) / (2 * s);
            m2 = gx * gx + gy * gy;
            for (int dj = -1; dj <= 1; ++dj)
              for (int di = -1; di <= 1; ++di) {
                if (di == 0 && dj == 0) continue;
                const double dz = at(i + di, j + dj) - z;
                m2 = std::max(m2, dz * dz / (s * s * (di * di + dj * dj)));
              }
            const double bend = std::pow(1 + m2, 1.5) / ballRadius - minCurv;
            steep = 0.25 * s * s * bend > tol;
          }
          out[size_t(i) + size_t(top.nx) * j] = sharp || steep;
        }
      },
      8);
  return out;
}

MeshLiftStats liftOnMesh(const MeshDrop& drop, const HeightMap& layout,
                         const std::vector<uint8_t>& sharp, std::vector<std::vector<Vec3d>>& passes,
                         double chordTol) {
  // Which CL cells see a sharp cell under their cutter. A flagged feature lies within half a
  // spacing of a sharp cell's ray along the test's direction (s/√2 on a diagonal), the contact
  // within R of the CL point in plan, and a CL point within s/√2 of its cell's ray: a cell is near
  // when a sharp cell's ray lies within R/s + 1 + 1/√2 cells of it. That disc is ≈ 0.8 of the
  // square of side 2(R/s + 1) that a separable dilation would give.
  const int nx = layout.nx, ny = layout.ny;
  const double rc = drop.radius() / layout.spacing + 1.0 + std::sqrt(0.5) + 1e-9;
  const int reach = int(std::ceil(rc));
  constexpr int kFar = 1 << 29;
  // Per row, the distance in cells to the nearest sharp cell of that row (kFar when none).
  std::vector<int> rowDist(sharp.size(), kFar);
  parallelFor(
      ny,
      [&](int64_t j) {
        int* d = rowDist.data() + size_t(nx) * size_t(j);
        const uint8_t* m = sharp.data() + size_t(nx) * size_t(j);
        int last = -kFar;
        for (int i = 0; i < nx; ++i) {
          if (m[i]) last = i;
          d[i] = i - last;
        }
        last = 2 * kFar;
        for (int i = nx - 1; i >= 0; --i) {
          if (m[i]) last = i;
          d[i] = std::min(d[i], last - i);
        }
      },
      16);
  std::vector<uint8_t> near(sharp.size(), 0);
  const double rc2 = rc * rc;
  parallelFor(
      ny,
      [&](int64_t jj) {
        const int j = int(jj);
        for (int i = 0; i < nx; ++i) {
          bool hit = false;
          for (int b = std::max(0, j - reach); b <= std::min(ny - 1, j + reach) && !hit; ++b) {
            const double h = rowDist[size_t(i) + size_t(nx) * size_t(b)];
            hit = h * h + double(b - j) * (b - j) <= rc2;
          }
          near[size_t(i) + size_t(nx) * size_t(j)] = hit;
        }
      },
      8);
  auto isNear = [&](const Vec3d& q) {
    const int i = int(std::lround((q.x() - layout.origin.x()) / layout.spacing));
    const int j = int(std::lround((q.y() - layout.origin.y()) / layout.spacing));
    return i < 0 || j < 0 || i >= nx || j >= ny || near[size_t(i) + size_t(nx) * j];
  };
  struct PassStats {
    size_t checked = 0, lifted = 0, inserted = 0;
    double maxLift = 0;
  };
  std::vector<PassStats> ps(passes.size());
  parallelFor(
      int64_t(passes.size()),
      [&](int64_t pi) {
        std::vector<Vec3d>& pass = passes[size_t(pi)];
        PassStats& st = ps[size_t(pi)];
        std::vector<uint8_t> flag(pass.size(), 0);
        for (size_t k = 0; k < pass.size(); ++k) {
          Vec3d& q = pass[k];
          if (!isNear(q)) continue;
          flag[k] = 1;
          ++st.checked;
          const double z = drop.dropZ(q.x(), q.y(), q.z());
          if (z > q.z() + 1e-6) ++st.lifted;
          st.maxLift = std::max(st.maxLift, z - q.z());
          q.z() = z;
        }
        std::vector<Vec3d> out;
        out.reserve(pass.size());
        // Midpoints of a sagging chord, in order, each on the mesh drop.
        auto refine = [&](auto&& self, const Vec3d& a, const Vec3d& b, int depth) -> void {
          const Vec3d m = 0.5 * (a + b);
          const double z = drop.dropZ(m.x(), m.y(), m.z() + chordTol);
          if (z <= m.z() + chordTol) return;
          const Vec3d mid(m.x(), m.y(), z);
          if (depth > 1) self(self, a, mid, depth - 1);
          out.push_back(mid);
          ++st.inserted;
          if (depth > 1) self(self, mid, b, depth - 1);
        };
        // Slope of the chord k−1 → k in its plan direction (0 when vertical).
        auto slope = [&](size_t k) {
          const double l = (pass[k].head<2>() - pass[k - 1].head<2>()).norm();
          return l > 0 ? (pass[k].z() - pass[k - 1].z()) / l : 0.0;
        };
        for (size_t k = 0; k < pass.size(); ++k) {
          if (k > 0 && (flag[k - 1] || flag[k])) {
            // Only where the path bends down next to the chord can the chord sag into the part: a
            // bend of Δ in slope over the chord (length L) sags by about Δ·L/2 at a kink inside.
            const double L = (pass[k].head<2>() - pass[k - 1].head<2>()).norm();
            const double s = slope(k);
            const double bend = std::max(k >= 2 ? slope(k - 1) - s : kInf,
                                         k + 1 < pass.size() ? s - slope(k + 1) : kInf);
            if (bend * L > chordTol) refine(refine, pass[k - 1], pass[k], 4);
          }
          out.push_back(pass[k]);
        }
        pass.swap(out);
      },
      1);
  MeshLiftStats st;
  for (const PassStats& p : ps) {
    st.checked += p.checked;
    st.lifted += p.lifted;
    st.inserted += p.inserted;
    st.maxLift = std::max(st.maxLift, p.maxLift);
  }
  return st;
}

}  // namespace voxcam::planner
