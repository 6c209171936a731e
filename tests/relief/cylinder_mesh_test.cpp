// The exact wrap against the --part-out mesh (cylinder_mesh.h): the closed-form ball drop on a
// polygonal cylinder, the drop against brute force on a stepped relief, and a planned 4-axis
// program over an image of one-pixel steps checked along every move with the exact distance to
// its own target mesh (CGAL, core/mesh_query.h) — the verify-level gouge the wrap must not make.
#include "planner/relief/cylinder_mesh.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>

#include "core/cutter.h"
#include "core/mesh_check.h"
#include "core/mesh_query.h"
#include "gcode/interpreter.h"
#include "gcode/post.h"
#include "planner/relief/relief_pipeline.h"
#include "planner/relief/span_edge.h"

using namespace voxcam;
using namespace voxcam::relief;
using voxcam::gcode::Move;
using voxcam::gcode::MoveKind;
using voxcam::gcode::MoveList;

namespace {

FieldGrid cylField(double W, double H, double step, double (*z)(double, double)) {
  FieldGrid f;
  f.nx = int(std::lround(W / step)) + 1;
  f.nv = int(std::lround(H / step)) + 1;
  f.sx = W / (f.nx - 1);
  f.sv = H / (f.nv - 1);
  f.z.resize(size_t(f.nx) * size_t(f.nv));
  for (int j = 0; j < f.nv; ++j)
    for (int i = 0; i < f.nx; ++i) f.at(i, j) = float(z(f.x(i), f.v(j)));
  return f;
}

// Centre of the ball (radius r) for the tool at machine (x, Z, A deg): the simulator's frame.
Vec3d centre(double x, double Z, double Adeg, double r) {
  const double A = degToRad(Adeg), c = Z + r;
  return Vec3d(x, -c * std::sin(A), c * std::cos(A));
}

struct Gouge {
  double atPoints = -kInf, alongMoves = -kInf;
};

// Deepest penetration of the ball into the mesh at the programmed points and along every feed
// move (joint-space linear, sampled every `step` mm of travel).
Gouge gougeOf(const MoveList& moves, const Mesh& part, double r, double step) {
  const MeshQuery q(part);
  Gouge g;
  for (const Move& m : moves) {
    if (m.kind != MoveKind::Feed) continue;
    g.atPoints = std::max(g.atPoints, r - q.signedDistance(centre(m.to[0], m.to[2], m.to[3], r)));
    const Vec3d a = centre(m.from[0], m.from[2], m.from[3], r);
    const Vec3d b = centre(m.to[0], m.to[2], m.to[3], r);
    const int n = std::max(1, int(std::ceil((b - a).norm() / step)));
    for (int k = 1; k < n; ++k) {
      const Vec4d p = m.from + (m.to - m.from) * (double(k) / n);
      g.alongMoves = std::max(g.alongMoves, r - q.signedDistance(centre(p[0], p[2], p[3], r)));
    }
  }
  g.alongMoves = std::max(g.alongMoves, g.atPoints);
  return g;
}

MoveList movesOf(const ReliefPlan& plan) {
  gcode::PostOptions po;
  po.inverseTimeRotary = true;
  return gcode::postedMoves(plan.toolpath, po);
}

// 48 × 32 px of three levels changing from one pixel to the next (scenes/make_relief_image.py
// --steps), as gray in [0, 1].
cv::Mat stepImage() {
  cv::Mat g(32, 48, CV_32FC1);
  for (int y = 0; y < g.rows; ++y)
    for (int x = 0; x < g.cols; ++x) {
      int v = (((x / 2) + (y / 3)) % 3) * 127;
      if (x % 7 == 3 || (y % 5 == 2 && x % 3 == 0)) v = 255;
      g.at<float>(y, x) = float(v / 255.0);
    }
  return g;
}

}  // namespace

TEST(CylinderBallDrop, PolygonalCylinderAnalytic) {
  // z = 0 everywhere: the mesh is a regular polygon of radius R (vertices on the circle).
  const double R = 5;
  FieldGrid f = cylField(6, 2 * kPi * R, 0.25, [](double, double) { return 0.0; });
  f.periodicV = true;
  f.nv -= 1;  // sample nv is sample 0 again
  f.z.resize(size_t(f.nx) * size_t(f.nv));
  const CylinderBallDrop d(cylinderSurface(f, R), 0.5);
  const auto& s = d.surface();
  const double dphi = s.phi[1] - s.phi[0];
  for (int j : {0, 7, 40}) {
    // Over a vertex row the ball rests on the vertices (the facets fall away from it) ...
    EXPECT_NEAR(d.tipRadius(3.0, s.phi[size_t(j)]), R, 1e-9);
    // ... and midway between rows on the chord facets, R cos(δ/2) from the axis.
    EXPECT_NEAR(d.tipRadius(3.0, s.phi[size_t(j)] + dphi / 2), R * std::cos(dphi / 2), 1e-9);
  }
  // A straight move along X at the tip radius touches the mesh without cutting in.
  EXPECT_LE(d.penetration(Vec3d(1, 0, R), Vec3d(5, 0, R)), 1e-9);
  EXPECT_NEAR(d.penetration(Vec3d(1, 0, R - 0.01), Vec3d(5, 0, R - 0.01)), 0.01, 1e-9);
}

TEST(CylinderBallDrop, MatchesBruteForceOnASteppedRelief) {
  const double R = 4, r = 0.5;
  const FieldGrid f = cylField(6, 8, 0.25, [](double x, double s) {
    return (int(std::floor(x / 0.25 + 0.5)) % 3 == 0 ? -0.6 : 0.0) + (s > 4 ? -0.3 : 0.0);
  });
  const CylinderBallDrop d(cylinderSurface(f, R), r);
  const Mesh mesh = cylinderSurfaceMesh(d.surface());
  // Brute force: the vertex drop over points spread densely over every triangle, in the tool's
  // frame. It can only be lower than the exact drop, and by little.
  std::vector<Vec3d> pts;
  for (const auto& t : mesh.triangles) {
    const Vec3d a = mesh.vertices[size_t(t[0])], b = mesh.vertices[size_t(t[1])],
                c = mesh.vertices[size_t(t[2])];
    if (a.x() == b.x() && b.x() == c.x()) continue;  // the end caps
    const int n = 24;
    for (int u = 0; u <= n; ++u)
      for (int v = 0; u + v <= n; ++v)
        pts.push_back(a + (b - a) * (u / double(n)) + (c - a) * (v / double(n)));
  }
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ux(0.5, 5.5), ua(0.05, 1.95);
  double worstLow = 0, worstHigh = 0;
  for (int k = 0; k < 60; ++k) {
    const double x = ux(rng), A = ua(rng);
    const Vec3d axis(0, -std::sin(A), std::cos(A)), side(0, std::cos(A), std::sin(A));
    double brute = -kInf;
    for (const Vec3d& p : pts) {
      const double lx = p.x() - x, ly = p.dot(side), h = p.dot(axis);
      const double d2 = lx * lx + ly * ly;
      if (d2 <= r * r) brute = std::max(brute, h + std::sqrt(r * r - d2) - r);
    }
    const double exact = d.tipRadius(x, A);
    worstLow = std::max(worstLow, brute - exact);
    worstHigh = std::max(worstHigh, exact - brute);
  }
  EXPECT_LE(worstLow, 1e-9) << "a mesh point lies inside the ball at the exact drop";
  EXPECT_LE(worstHigh, 2e-3) << "the exact drop is far above every mesh point";
}

// A partial wrap's part has radial walls at A = 0 and A = H/R (pixel_footprint.h): the relief
// spans exactly the image's arc, the solid is valid (walls of zero height left out, end caps
// triangulated around the walls), and the ball dropped onto the walls' top edges rests exactly as
// the analytic floor of the stock beyond says (span_edge.h, an independent derivation).
TEST(CylinderBallDrop, PartialWrapWallsSpanTheArcExactly) {
  const double R = 4, H = 6, r = 0.5;
  // Deep everywhere but for a white band through the middle of the first row: walls of both
  // kinds (a full-height one and none) along the edge at A = 0.
  const FieldGrid f =
      cylField(5, H, 0.25, [](double x, double) { return x > 2 && x < 3 ? 0.0 : -1.0; });
  const FieldGrid g = cylField(
      5, H, 0.25, [](double x, double s) { return s < 0.1 && x > 2 && x < 3 ? 0.0 : -1.0; });
  for (const FieldGrid* field : {&f, &g}) {
    const CylinderSurface cs = cylinderSurface(*field, R);
    const Mesh mesh = cylinderSurfaceMesh(cs);
    const MeshReport rep = checkMesh(mesh);
    EXPECT_TRUE(rep.valid()) << rep.summary();
    double lo = kInf, hi = -kInf;
    for (size_t t = 0; t < mesh.triangles.size(); ++t) {
      const Vec3d a = mesh.corner(t, 0), b = mesh.corner(t, 1), c = mesh.corner(t, 2);
      if (a.x() == b.x() && b.x() == c.x()) continue;  // end caps
      bool below = false;
      for (const Vec3d& p : {a, b, c}) below |= std::hypot(p.y(), p.z()) < R - 1e-9;
      if (!below) continue;
      for (const Vec3d& p : {a, b, c}) {
        lo = std::min(lo, std::atan2(-p.y(), p.z()));
        hi = std::max(hi, std::atan2(-p.y(), p.z()));
      }
    }
    EXPECT_NEAR(lo, 0, 1e-12);
    EXPECT_NEAR(hi, H / R, 1e-12);
  }
  const CylinderBallDrop d(cylinderSurface(f, R), r);
  const CylinderEdge edge(Cutter::ball(2 * r), R);
  for (const double s : {0.0, 0.05, 0.15, 0.3, 0.45}) {
    // Over the deep part (x = 1) the ball is held by the wall's top edge at A = 0 alone.
    EXPECT_NEAR(d.tipRadius(1.0, s / R), edge.floor(s / R), 1e-9) << "s " << s;
    EXPECT_NEAR(d.tipRadius(1.0, (H - s) / R), edge.floor(s / R), 1e-9) << "s " << s;
  }
  EXPECT_NEAR(d.tipRadius(1.0, 0.5 * H / R), R - 1, 1e-2);  // mid-arc: on the floor's polygon
}

// Failed with CL points that were only gouge-free against the grid samples: 38.6 µm at the CL
// points themselves (the ball's contact on a slope falls between samples, on a facet or an edge
// of the mesh the samples do not see); now 0.00 µm at the points and ≤ 0.2 µm along moves (the
// split tolerance).
TEST(CylinderBallDrop, PlannedProgramIsGougeFreeAgainstItsPart) {
  ReliefJobOptions o;
  o.width = 12;  // 0.25 mm per pixel, 8 mm around
  o.depth = 0.8;
  o.tool = "ball:1";
  o.stepover = 0.2;
  o.cylinderRadius = 4;
  o.smooth = "none";
  o.wrap = "exact";
  o.progress = false;
  const ReliefPlan plan = planRelief(stepImage(), o);
  const Mesh part = reliefPartMesh(plan);
  const Gouge g = gougeOf(movesOf(plan), part, 0.5, 0.004);
  std::printf("one-pixel steps on R 4: penetration %.2f um at the points, %.2f um along moves\n",
              1e3 * g.atPoints, 1e3 * g.alongMoves);
  EXPECT_LE(g.atPoints, 1e-4);
  EXPECT_LE(g.alongMoves, 3e-4);
  // Not lifted off the part: somewhere the ball touches it.
  EXPECT_GE(g.atPoints, -1e-4);
}

// Diagnosis of a written program against its --part-out STL: VOXCAM_RELIEF_DIAG=G.ngc,PART.stl,R.
TEST(CylinderBallDrop, DiagnoseProgramFromEnv) {
  const char* env = std::getenv("VOXCAM_RELIEF_DIAG");
  if (!env) GTEST_SKIP() << "VOXCAM_RELIEF_DIAG not set";
  std::string s(env);
  const size_t a = s.find(','), b = s.find(',', a + 1);
  const MoveList moves = gcode::interpretFile(s.substr(0, a));
  const Mesh part = loadMesh(s.substr(a + 1, b - a - 1));
  const double r = std::atof(s.substr(b + 1).c_str());
  const Gouge g = gougeOf(moves, part, r, 0.01);
  std::printf("diag: penetration %.2f um at the points, %.2f um along moves\n", 1e3 * g.atPoints,
              1e3 * g.alongMoves);
}
