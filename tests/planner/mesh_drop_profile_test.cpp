// The exact mesh drop of cutters with a convex profile (planner/mesh_drop.h: bull nose, vee,
// drill, taper, generalized) against closed forms — a horizontal facet, inclined planes, a single
// corner, a horizontal edge — and against a brute force that knows nothing of the contact cases:
// Cutter::heightAt on line searches along a single edge and over random triangle soups, with a
// dense sampling of every triangle that the drop must never fall below.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "core/cutter.h"
#include "core/errors.h"
#include "planner/mesh_drop.h"
#include "planner/mesh_drop_cases.h"
#include "planner/test_parts.h"

using namespace voxcam;
using namespace voxcam::planner;

namespace {

using Tri = std::array<Vec3d, 3>;

// The bull nose bull:6:1: flat bottom to r1 = 2, corner radius 1, radius 3.
constexpr double kR1 = 2, kRc = 1, kR = 3;
double bullHeight(double rho) {
  if (rho <= kR1) return 0;
  const double u = rho - kR1;
  return kRc - std::sqrt(kRc * kRc - u * u);
}

// The tip needed to touch p with the cutter's axis over (x, y): p.z − heightAt(ρ), -inf beyond
// the radius (a ρ past it by rounding only is taken at the radius).
double tipFor(const Cutter& cut, const Vec3d& p, double x, double y) {
  const double R = cut.radius();
  double rho = std::hypot(p.x() - x, p.y() - y);
  if (rho > R && rho <= R * (1 + 1e-12)) rho = R;
  const double h = cut.heightAt(rho);
  return std::isinf(h) ? -kInf : p.z() - h;
}

// Maximum of a function concave on [lo, hi]: the best of n samples, then golden sections in the
// two sample gaps around it (to the last bit of the abscissa).
template <typename F>
double lineMax(F&& f, double lo, double hi, int n = 64) {
  if (!(hi >= lo)) return -kInf;
  double best = -kInf;
  int bi = 0;
  for (int i = 0; i <= n; ++i) {
    const double v = f(lo + (hi - lo) * i / n);
    if (v > best) best = v, bi = i;
  }
  double a = lo + (hi - lo) * std::max(bi - 1, 0) / n, b = lo + (hi - lo) * std::min(bi + 1, n) / n;
  const double g = (std::sqrt(5.0) - 1) / 2;
  double c = b - g * (b - a), d = a + g * (b - a), fc = f(c), fd = f(d);
  for (int it = 0; it < 200 && b - a > 0; ++it) {
    if (fc >= fd) {
      b = d, d = c, fd = fc, c = b - g * (b - a), fc = f(c);
    } else {
      a = c, c = d, fc = fd, d = a + g * (b - a), fd = f(d);
    }
  }
  return std::max({best, fc, fd, f(a), f(b)});
}

// Brute force along segment p-q: the part within the cutter's radius (a quadratic in the
// segment's parameter), then lineMax of tipFor (concave there for a convex profile).
double bruteEdge(const Cutter& cut, const Vec3d& p, const Vec3d& q, double x, double y) {
  const Vec2d e = (q - p).head<2>(), w = p.head<2>() - Vec2d(x, y);
  const double A = e.squaredNorm(), B = 2 * e.dot(w), R = cut.radius();
  const double C = w.squaredNorm() - R * R;
  if (A < 1e-20) return std::max(tipFor(cut, p, x, y), tipFor(cut, q, x, y));
  const double disc = B * B - 4 * A * C;
  if (disc < 0) return -kInf;
  const double t0 = std::max(0.0, (-B - std::sqrt(disc)) / (2 * A));
  const double t1 = std::min(1.0, (-B + std::sqrt(disc)) / (2 * A));
  return lineMax([&](double t) { return tipFor(cut, p + t * (q - p), x, y); }, t0, t1);
}

// Brute force on a triangle: its corners, bruteEdge on its edges and, for the facet, lineMax of
// the plane's rise minus the profile along the uphill ray (the highest tip over the whole plane;
// kept where that contact falls inside the triangle). On the triangle ∩ disk the tip needed is
// concave, so its maximum is there or on the boundary.
double bruteTriangle(const Cutter& cut, const Tri& t, double x, double y) {
  double best = -kInf;
  for (int k = 0; k < 3; ++k) {
    best = std::max(best, tipFor(cut, t[k], x, y));
    best = std::max(best, bruteEdge(cut, t[k], t[(k + 1) % 3], x, y));
  }
  Vec3d n = (t[1] - t[0]).cross(t[2] - t[0]);
  if (!(n.norm() > 0)) return best;
  n.normalize();
  if (n.z() < 1e-9) return best;
  const double nh = n.head<2>().norm();
  const Vec2d up = nh > 0 ? Vec2d(-n.x() / nh, -n.y() / nh) : Vec2d(0, 0);
  auto planeZ = [&](const Vec2d& q) {
    return t[0].z() - (n.x() * (q.x() - t[0].x()) + n.y() * (q.y() - t[0].y())) / n.z();
  };
  const Vec2d c(x, y);
  auto rise = [&](double rho) { return planeZ(c + rho * up) - cut.heightAt(rho); };
  // The abscissa of the best: a second golden search would only repeat lineMax; scan and refine.
  double rhoBest = 0, fBest = rise(0);
  const int n0 = 4096;
  for (int i = 1; i <= n0; ++i) {
    const double r = cut.radius() * i / n0, v = rise(r);
    if (v > fBest) fBest = v, rhoBest = r;
  }
  double a = std::max(0.0, rhoBest - cut.radius() / n0),
         b = std::min(cut.radius(), rhoBest + cut.radius() / n0);
  const double g = (std::sqrt(5.0) - 1) / 2;
  for (int it = 0; it < 200 && b - a > 0; ++it) {
    const double c1 = b - g * (b - a), d1 = a + g * (b - a);
    if (rise(c1) >= rise(d1))
      b = d1;
    else
      a = c1;
  }
  const double rho = rise(a) >= fBest ? a : rhoBest;
  const Vec2d q = c + rho * up;
  // Plan barycentric inside test (a contact on the border is the edges' anyway).
  const Vec2d p0 = t[0].head<2>(), p1 = t[1].head<2>(), p2 = t[2].head<2>();
  const double det = (p1 - p0).x() * (p2 - p0).y() - (p2 - p0).x() * (p1 - p0).y();
  const double u = ((p1 - q).x() * (p2 - q).y() - (p2 - q).x() * (p1 - q).y()) / det;
  const double v = ((p2 - q).x() * (p0 - q).y() - (p0 - q).x() * (p2 - q).y()) / det;
  if (u >= 0 && v >= 0 && 1 - u - v >= 0) best = std::max(best, std::max(rise(rho), fBest));
  return best;
}

// The highest tip over a dense barycentric grid of the triangle (points of the triangle, so the
// drop may never be below it: the gouge test that assumes nothing about where contacts lie).
double sampledTriangle(const Cutter& cut, const Tri& t, double x, double y, int n = 48) {
  double best = -kInf;
  for (int i = 0; i <= n; ++i)
    for (int j = 0; i + j <= n; ++j) {
      const double u = double(i) / n, v = double(j) / n;
      best = std::max(best, tipFor(cut, t[0] + u * (t[1] - t[0]) + v * (t[2] - t[0]), x, y));
    }
  return best;
}

Mesh soupMesh(const std::vector<Tri>& tris) {
  Mesh m;
  for (const Tri& t : tris) {
    const int b = int(m.vertices.size());
    for (const Vec3d& p : t) m.vertices.push_back(p);
    m.triangles.emplace_back(b, b + 1, b + 2);
  }
  return m;
}

// Up-facing random triangles over [0, 16]², sides up to ~7 mm; every third one on a 0.5 mm
// lattice (horizontal facets and edges, corners and edges straight under the axis), every fifth
// one steep.
std::vector<Tri> randomSoup(uint32_t seed, int count) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Tri> out;
  for (int k = 0; k < count; ++k) {
    const bool lattice = k % 3 == 0, steep = k % 5 == 0;
    const Vec3d o(16 * u(rng), 16 * u(rng), 5 * u(rng));
    Tri t;
    for (Vec3d& p : t) {
      p = o + Vec3d(7 * u(rng) - 3.5, 7 * u(rng) - 3.5, (steep ? 20 : 3) * u(rng));
      if (lattice) p = (2 * p).array().round() / 2;
      if (lattice && k % 2 == 0) p.z() = o.z();  // horizontal
    }
    if ((t[1] - t[0]).cross(t[2] - t[0]).z() < 0) std::swap(t[1], t[2]);
    out.push_back(t);
  }
  return out;
}

const char* const kProfileTools[] = {
    "bull:6:1",
    "bull:10:1",
    "bull:4:2",
    "bull:6:0.25",
    "vee:6:90",
    "vee:4:60",
    "drill:5",
    "taper:6:1:20",
    "taper:4:0:40",
    R"({"R1": 1, "R2": 1, "beta1_deg": 10, "beta2_deg": 20, "L": 3})",   // cone, torus, cone
    R"({"R1": 0, "R2": 1.5, "beta1_deg": 30, "beta2_deg": 0, "L": 0})",  // pointed torus
    R"({"R1": 1.5, "R2": 0, "beta1_deg": 20, "beta2_deg": 40, "L": 2})"  // cone-cone kink
};

}  // namespace

TEST(MeshDropProfile, SupportsEveryConvexProfile) {
  for (const char* tool : kProfileTools)
    EXPECT_TRUE(MeshDrop::supports(Cutter::parse(tool))) << tool;
  // A bottom cone steeper than the upper cone: a concave kink, the height-map drop's.
  const Cutter concave =
      Cutter::parse(R"({"R1": 1, "R2": 0, "beta1_deg": 60, "beta2_deg": 45, "L": 2})");
  EXPECT_FALSE(MeshDrop::supports(concave));
  const Mesh box = boxMesh(Aabb{Vec3d(0, 0, 0), Vec3d(4, 4, 2)});
  EXPECT_THROW(MeshDrop(box, concave), InputError);
}

// A horizontal facet: the flat bottom rests on it, the tip at the facet's height exactly, also
// overhanging its edge by up to the flat's radius; past that the corner radius rolls off the
// edge (z − h(δ)), and past the cutter's radius nothing is touched.
TEST(MeshDropProfile, BullOnAHorizontalFacetRestsItsTipOnIt) {
  const Mesh box = boxMesh(Aabb{Vec3d(0, 0, 0), Vec3d(40, 30, 5)});
  const MeshDrop bull(box, Cutter::parse("bull:6:1"));
  const MeshDrop vee(box, Cutter::parse("vee:6:90"));
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ux(0.5, 39.5), uy(0.5, 29.5);
  for (int n = 0; n < 500; ++n) {
    const double x = ux(rng), y = uy(rng);
    ASSERT_EQ(bull.dropZ(x, y), 5.0) << x << " " << y;
    ASSERT_EQ(vee.dropZ(x, y), 5.0) << x << " " << y;
  }
  for (double delta = 0.01; delta < 3.2; delta += 0.0731) {
    const double x = 40 + delta, y = 15;
    if (delta <= kR1)
      EXPECT_EQ(bull.dropZ(x, y), 5.0) << delta;
    else if (delta < kR)
      EXPECT_NEAR(bull.dropZ(x, y), 5 - bullHeight(delta), 1e-12) << delta;
    else
      EXPECT_EQ(bull.dropZ(x, y), -kInf) << delta;
    if (delta < kR) {
      EXPECT_NEAR(vee.dropZ(x, y), 5 - delta, 1e-12) << delta;  // the 45° cone
    }
  }
}

// An inclined plane (one height field of coplanar triangles): the corner radius' tube touches
// the plane where the torus' centre circle, at tip + r, is r from it along the normal:
// tip = z(c) + r1·tan θ + r / cos θ − r. A vee's cone tip touches a plane shallower than its
// flank, its rim a steeper one; a taper's flat tip touches at its rim r1 below the cone's slope.
TEST(MeshDropProfile, OnAnInclinedPlaneMatchesTheOffsetSurface) {
  struct Slope {
    double a, b;
  };
  for (const Slope s : {Slope{0.3, 0}, Slope{0.5, -0.4}, Slope{0.7, 0.7}, Slope{1.5, 0.7},
                        Slope{-3, 1}, Slope{0.2, -4.5}}) {
    auto plane = [&](double x, double y) { return 10 + s.a * x + s.b * y; };
    const Mesh m = heightFieldMesh(plane, 0, 40, 0, 40, 3, 5, -300);
    const double tanT = std::hypot(s.a, s.b), secT = std::sqrt(1 + tanT * tanT);
    const MeshDrop bull(m, Cutter::parse("bull:6:1"));
    const MeshDrop vee(m, Cutter::parse("vee:6:90"));        // flank slope 1, height 3
    const MeshDrop taper(m, Cutter::parse("taper:6:2:30"));  // flat to 1, cone slope cot 15°
    const Cutter tp = Cutter::parse("taper:6:2:30");
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(5, 35);
    for (int n = 0; n < 300; ++n) {
      const double x = u(rng), y = u(rng), z = plane(x, y);
      ASSERT_NEAR(bull.dropZ(x, y), z + kR1 * tanT + kRc * secT - kRc, 1e-10) << s.a << " " << x;
      ASSERT_NEAR(vee.dropZ(x, y), tanT < 1 ? z : z + 3 * tanT - 3, 1e-10) << s.a << " " << x;
      const double cot15 = 1 / std::tan(kPi / 12);
      ASSERT_NEAR(taper.dropZ(x, y), tanT < cot15 ? z + tanT : z + 3 * tanT - tp.profileHeight(),
                  1e-10)
          << s.a << " " << x;
    }
  }
}

// A corner: the apex of a needle whose edges fall more steeply (slope 50) than any profile slope
// met below it, so the apex holds the cutter up wherever it lies under the cutter:
// tip = apex z − h(ρ), ρ its plan distance from the axis.
TEST(MeshDropProfile, OnASingleCornerIsTheProfileAtItsDistance) {
  const Vec3d apex(10, 10, 20);
  Mesh m;
  m.vertices.push_back(apex);
  for (int k = 0; k < 3; ++k) {
    const double a = 2 * kPi * k / 3;
    m.vertices.emplace_back(10 + 0.4 * std::cos(a), 10 + 0.4 * std::sin(a), 0);
  }
  for (int k = 0; k < 3; ++k) m.triangles.emplace_back(1 + k, 1 + (k + 1) % 3, 0);
  m.triangles.emplace_back(1, 3, 2);  // the base, facing down
  for (const char* tool : {"bull:6:1", "vee:6:90", "drill:5",
                           R"({"R1": 1, "R2": 1, "beta1_deg": 10, "beta2_deg": 20, "L": 3})"}) {
    const Cutter cut = Cutter::parse(tool);
    const MeshDrop d(m, cut);
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> ua(0, 2 * kPi);
    for (double rho : {0.0, 0.5, 1.0, 1.9, 2.0, 2.3, 2.7, 2.95, 2.99}) {
      if (rho >= cut.radius()) continue;
      const double a = ua(rng), x = 10 + rho * std::cos(a), y = 10 + rho * std::sin(a);
      EXPECT_NEAR(d.dropZ(x, y), 20 - cut.heightAt(rho), 1e-12) << tool << " rho " << rho;
      if (std::string(tool) == "bull:6:1") {
        EXPECT_NEAR(d.dropZ(x, y), 20 - bullHeight(rho), 1e-12);
      }
    }
  }
}

// An edge alone: the top edge of a vertical fin (every point of the fin lies below the edge in
// plan), rising with slopes 0 to 3. Horizontal: z − h(d) in closed form, d the plan distance of
// its line; inclined: the brute force along the edge (lineMax of z − heightAt).
TEST(MeshDropProfile, OnASingleEdgeMatchesAOneDimensionalSearch) {
  for (const double slope : {0.0, 0.05, 0.4, 1.0, 3.0}) {
    const Vec3d a(5, 10, 10);
    const double len = std::hypot(20.0, 4.0);
    const Vec3d b(25, 14, 10 + slope * len);
    Mesh m;
    m.vertices = {a, b, Vec3d(15, 12, -100)};  // below the edge's plan midpoint: vertical
    m.triangles.emplace_back(0, 1, 2);
    const Vec2d dir = (b - a).head<2>().normalized(), across(-dir.y(), dir.x());
    for (const char* tool : kProfileTools) {
      const Cutter cut = Cutter::parse(tool);
      const MeshDrop d(m, cut);
      for (double f : {0.3, 0.45, 0.6})
        for (double off : {0.0, 0.5, 1.0, 1.99, 2.0, 2.5, 2.9, 2.99, -1.3, -2.7}) {
          if (std::abs(off) >= cut.radius()) continue;
          const Vec2d c = a.head<2>() + f * len * dir + off * across;
          const double truth = bruteEdge(cut, a, b, c.x(), c.y());
          ASSERT_NEAR(d.dropZ(c.x(), c.y()), truth, 1e-11)
              << tool << " slope " << slope << " at " << f << ", " << off;
          if (slope == 0) {
            ASSERT_NEAR(d.dropZ(c.x(), c.y()), 10 - cut.heightAt(std::abs(off)), 1e-12) << tool;
          }
        }
    }
  }
}

// Random soups of triangles (random, on a lattice, horizontal, steep): the drop equals the brute
// force of every triangle to 1e-10 mm, and no sample of any triangle lies above the cutter.
TEST(MeshDropProfile, MatchesTheBruteForceOnRandomTriangles) {
  const std::vector<Tri> soup = randomSoup(21, 60);
  const Mesh mesh = soupMesh(soup);
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> u(-1, 17);
  for (const char* tool : kProfileTools) {
    const Cutter cut = Cutter::parse(tool);
    const MeshDrop d(mesh, cut);
    std::vector<Vec2d> at;
    for (int n = 0; n < 150; ++n) at.emplace_back(u(rng), u(rng));
    for (int k = 0; k < 20; ++k) {  // straight over corners and edge midpoints (lattice ones)
      const Tri& t = soup[size_t(3 * k)];
      at.push_back(t[k % 3].head<2>());
      at.push_back(0.5 * (t[0] + t[1]).head<2>());
    }
    double worst = 0;
    size_t touched = 0, offCorner = 0;
    for (const Vec2d& c : at) {
      double truth = -kInf, sampled = -kInf, corner = -kInf;
      for (const Tri& t : soup) {
        const double reach = cut.radius();
        if (std::min({t[0].x(), t[1].x(), t[2].x()}) > c.x() + reach ||
            std::max({t[0].x(), t[1].x(), t[2].x()}) < c.x() - reach ||
            std::min({t[0].y(), t[1].y(), t[2].y()}) > c.y() + reach ||
            std::max({t[0].y(), t[1].y(), t[2].y()}) < c.y() - reach)
          continue;
        truth = std::max(truth, bruteTriangle(cut, t, c.x(), c.y()));
        sampled = std::max(sampled, sampledTriangle(cut, t, c.x(), c.y()));
        for (const Vec3d& p : t) corner = std::max(corner, tipFor(cut, p, c.x(), c.y()));
      }
      const double z = d.dropZ(c.x(), c.y());
      if (std::isinf(truth)) {
        ASSERT_EQ(z, truth) << tool;
        continue;
      }
      ASSERT_NEAR(z, truth, 1e-10) << tool << " at " << c.x() << ", " << c.y();
      ASSERT_GE(z, sampled - 1e-12) << tool << " at " << c.x() << ", " << c.y();
      worst = std::max(worst, std::abs(z - truth));
      ++touched;
      offCorner += truth > corner + 1e-6;
    }
    // Most points touch, many of those on an edge or a facet, not a corner.
    EXPECT_GT(touched, at.size() * 3 / 4) << tool;
    EXPECT_GT(offCorner, touched / 5) << tool;
    char note[96];
    std::snprintf(note, sizeof note, "%.3g mm over %zu points, %zu off corners", worst, touched,
                  offCorner);
    RecordProperty(std::string("worst ") + tool, note);
  }
}

// The profile path on a profile that is a ball or a flat end gives the closed forms' drops (to
// rounding): the generic contacts reduce to theirs.
TEST(MeshDropProfile, ABallOrFlatProfileGivesTheClosedForms) {
  const Mesh part = testcases::freeformPart(40);
  const testcases::DropQueries q = testcases::randomQueries(3000, 9);
  const MeshDrop ball(part, Cutter::parse("ball:3"));
  const MeshDrop ballProfile(part, Cutter::parse(R"({"R2": 1.5})"));
  const MeshDrop flat(part, Cutter::parse("flat:4"));
  const MeshDrop flatProfile(part, Cutter::parse(R"({"R1": 2})"));
  size_t touched = 0;
  for (size_t k = 0; k < q.atLeast.size(); ++k) {
    const double x = q.xy[2 * k], y = q.xy[2 * k + 1];
    const double zb = ball.dropZ(x, y), zf = flat.dropZ(x, y);
    if (std::isinf(zb)) {
      EXPECT_EQ(ballProfile.dropZ(x, y), zb);
      continue;
    }
    ++touched;
    ASSERT_NEAR(ballProfile.dropZ(x, y), zb, 1e-11) << x << " " << y;
    ASSERT_NEAR(flatProfile.dropZ(x, y), zf, 1e-11) << x << " " << y;
  }
  EXPECT_GT(touched, 2000u);
}
