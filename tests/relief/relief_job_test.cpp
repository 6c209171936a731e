// The whole relief job: image file → G-code (flat and 4-axis) read back by our interpreter, the
// target part watertight with the expected volume, roughing above the part, continuous A, G93,
// and bad options.
#include "planner/relief/relief_job.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <optional>

#include "core/cutter.h"
#include "core/errors.h"
#include "core/mesh_check.h"
#include "gcode/interpreter.h"
#include "planner/relief/relief_pipeline.h"

using namespace voxcam;
using namespace voxcam::relief;

namespace {

std::string tmp(const std::string& name) { return ::testing::TempDir() + "relief_job_" + name; }

// 60 × 40 px: white with a dark round dimple (cone) and a black bar.
std::string writeImage() {
  cv::Mat m(40, 60, CV_8UC1, cv::Scalar(255));
  for (int r = 0; r < 40; ++r)
    for (int c = 0; c < 60; ++c) {
      const double d = std::hypot(c - 20, r - 20);
      if (d < 12) m.at<uint8_t>(r, c) = uint8_t(255 * d / 12);
      if (c >= 40 && c < 46 && r >= 8 && r < 32) m.at<uint8_t>(r, c) = 0;
    }
  const std::string p = tmp("img.png");
  cv::imwrite(p, m);
  return p;
}

ReliefJobOptions base() {
  ReliefJobOptions o;
  o.imagePath = writeImage();
  o.width = 30;  // 0.5 mm pixels, 20 mm high
  o.depth = 2;
  o.tool = "ball:2";
  o.stepover = 0.5;
  o.progress = false;
  return o;
}

}  // namespace

TEST(ReliefJob, FlatProgramAndPart) {
  ReliefJobOptions o = base();
  o.outPath = tmp("flat.ngc");
  o.partOut = tmp("flat.stl");
  o.roughTool = "flat:4";
  o.stepdown = 0.8;
  o.allowance = 0.3;
  const nlohmann::json j = runReliefJob(o);
  EXPECT_EQ(j["mode"], "flat");
  EXPECT_NEAR(j["size_mm"][1].get<double>(), 20, 1e-9);
  const gcode::MoveList moves = gcode::interpretFile(o.outPath);
  ASSERT_GT(moves.size(), 100u);
  double zmin = kInf, xmax = -kInf;
  for (const auto& m : moves) {
    zmin = std::min(zmin, m.to.z());
    xmax = std::max(xmax, m.to.x());
    EXPECT_EQ(m.to[3], 0.0);
  }
  EXPECT_GE(zmin, -2 - 1e-3);
  EXPECT_LT(zmin, -1.0);  // the ball reaches into the bar (6 px = 3 mm wide, 2 mm deep)
  EXPECT_NEAR(xmax, 30, 1e-3);
  EXPECT_LT(j["finish"]["points"].get<size_t>(), j["finish"]["dense_points"].get<size_t>());
  const Mesh part = loadMesh(o.partOut);
  const MeshReport rep = checkMesh(part);
  EXPECT_TRUE(rep.valid()) << rep.summary();
  // Volume: the block (to 2 mm below the deepest point) minus the cut-away relief.
  const Aabb b = part.bounds();
  EXPECT_NEAR(b.min.z(), -4, 0.05);
  EXPECT_GT(part.volume(), 0.9 * 30 * 20 * 4 - 30 * 20 * 2);
  EXPECT_LT(part.volume(), 30 * 20 * 4);
}

TEST(ReliefJob, CylinderExactProgramIsFourAxisWithContinuousA) {
  for (const char* dir : {"u", "v"}) {
    ReliefJobOptions o = base();
    o.cylinderRadius = 8;
    o.fullWrap = true;  // 20 mm of image over 2π·8 = 50.3 mm
    o.direction = dir;
    o.outPath = tmp(std::string("cyl_") + dir + ".ngc");
    o.partOut = tmp(std::string("cyl_") + dir + ".stl");
    o.inverseTime = true;
    const nlohmann::json j = runReliefJob(o);
    EXPECT_EQ(j["mode"], "cylinder");
    EXPECT_NEAR(j["size_mm"][1].get<double>(), 2 * kPi * 8, 1e-9);
    std::ifstream f(o.outPath);
    const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    if (std::string(dir) == "v") {
      EXPECT_NE(text.find("G93"), std::string::npos);  // feeds turning A
    }
    const gcode::MoveList moves = gcode::interpretFile(o.outPath);
    double amax = 0, rmin = kInf;
    for (const auto& m : moves) {
      EXPECT_NEAR(m.to.y(), 0, 1e-9);
      amax = std::max(amax, m.to[3]);
      if (m.kind == gcode::MoveKind::Feed) {
        rmin = std::min(rmin, m.to.z());
        // Within a pass A never jumps (no unwinding): each feed turns at most 5°.
        EXPECT_LE(std::abs(m.to[3] - m.from[3]), 5.0 + 1e-9) << "line " << m.line;
      }
    }
    EXPECT_GT(amax, 300);
    EXPECT_GE(rmin, 8 - 2 - 1e-3);
    EXPECT_LT(rmin, 7.0);
    const Mesh part = loadMesh(o.partOut);
    const MeshReport rep = checkMesh(part);
    EXPECT_TRUE(rep.valid()) << rep.summary();
    EXPECT_LT(part.volume(), kPi * 64 * 30);
    EXPECT_GT(part.volume(), kPi * 36 * 30);
    EXPECT_NEAR(part.bounds().max.z(), 8, 1e-3);
  }
}

TEST(ReliefJob, CylinderPartialWrapPartIsClosed) {
  ReliefJobOptions o = base();
  o.cylinderRadius = 10;
  o.wrap = "paper";
  o.outPath = tmp("cylp.ngc");
  o.partOut = tmp("cylp.stl");
  runReliefJob(o);
  const Mesh part = loadMesh(o.partOut);
  const MeshReport rep = checkMesh(part);
  EXPECT_TRUE(rep.valid()) << rep.summary();
}

namespace {

// A black image (everything cut to −depth), so the relief reaches every edge of the span.
std::string blackImage(int cols, int rows) {
  const std::string p = tmp("black_" + std::to_string(cols) + "x" + std::to_string(rows) + ".png");
  cv::imwrite(p, cv::Mat(rows, cols, CV_8UC1, cv::Scalar(0)));
  return p;
}

double angleOf(const Vec3d& p) { return std::atan2(-p.y(), p.z()); }  // A of a workpiece point

}  // namespace

// The part --part-out writes spans the image's nominal footprint (pixel_footprint.h) to 1 µm: the
// issue's case, 400 × 200 px 40 mm wide on R 15, had its walls one pixel (0.1 mm) beyond both
// ends of the arc (A = −0.38° and 76.78° instead of 0° and 76.39°), and the flat part fell short
// of Y = 0 by up to a grid step when H was not a whole number of steps.
TEST(ReliefJob, PartSpansTheImageExactly) {
  constexpr double kTol = 1e-3;  // mm
  {
    ReliefJobOptions o = base();
    o.imagePath = blackImage(400, 200);
    o.width = 40;  // 0.1 mm per pixel, 20 mm around: an arc of 20/15 rad
    o.depth = 1.5;
    o.stepover = 2;
    o.cylinderRadius = 15;
    o.wrap = "exact";
    o.outPath = tmp("span_cyl.ngc");
    o.partOut = tmp("span_cyl.stl");
    runReliefJob(o);
    const Mesh part = loadMesh(o.partOut);
    MeshCheckOptions quick;
    quick.selfIntersections = false;  // 750k faces; the small case below checks them
    const MeshReport rep = checkMesh(part, quick);
    EXPECT_TRUE(rep.valid()) << rep.summary();
    const double R = 15, arc = 20.0 / 15;
    EXPECT_NEAR(part.bounds().min.x(), 0, kTol);
    EXPECT_NEAR(part.bounds().max.x(), 40, kTol);
    // The relief: every face below the blank's radius (the end caps aside), and its angles.
    double aLo = kInf, aHi = -kInf;
    for (size_t t = 0; t < part.triangles.size(); ++t) {
      const Vec3d a = part.corner(t, 0), b = part.corner(t, 1), c = part.corner(t, 2);
      if (a.x() == b.x() && b.x() == c.x()) continue;  // an end cap
      const double rho =
          std::min({std::hypot(a.y(), a.z()), std::hypot(b.y(), b.z()), std::hypot(c.y(), c.z())});
      if (!(rho < R - 1e-4)) continue;
      for (const Vec3d& p : {a, b, c}) {
        aLo = std::min(aLo, angleOf(p));
        aHi = std::max(aHi, angleOf(p));
      }
    }
    EXPECT_NEAR(aLo * R, 0, kTol) << "A " << radToDeg(aLo) << "°";
    EXPECT_NEAR(aHi * R, arc * R, kTol) << "A " << radToDeg(aHi) << "° of " << radToDeg(arc);
  }
  {
    // The walls of a black image's part are a valid solid (no self-intersections either), for
    // both wraps.
    for (const char* wrap : {"exact", "paper"}) {
      ReliefJobOptions o = base();
      o.imagePath = blackImage(60, 40);
      o.cylinderRadius = 10;
      o.wrap = wrap;
      o.outPath = tmp("span_cyl_small.ngc");
      o.partOut = tmp("span_cyl_small.stl");
      runReliefJob(o);
      const MeshReport rep = checkMesh(loadMesh(o.partOut));
      EXPECT_TRUE(rep.valid()) << wrap << ": " << rep.summary();
    }
  }
  // Flat: the four edges, with a height that is no whole number of pixels or grid steps.
  for (const double height : {0.0, 20.3}) {
    ReliefJobOptions o = base();
    o.imagePath = blackImage(60, 40);
    if (height > 0) o.height = height;
    o.outPath = tmp("span_flat.ngc");
    o.partOut = tmp("span_flat.stl");
    runReliefJob(o);
    const Mesh part = loadMesh(o.partOut);
    EXPECT_TRUE(checkMesh(part).valid());
    const Aabb b = part.bounds();
    const double H = height > 0 ? height : 20;
    EXPECT_NEAR(b.min.x(), 0, kTol);
    EXPECT_NEAR(b.max.x(), 30, kTol);
    EXPECT_NEAR(b.min.y(), 0, kTol) << "H " << H;
    EXPECT_NEAR(b.max.y(), H, kTol) << "H " << H;
    EXPECT_NEAR(b.max.z(), -2, 1e-4);  // black everywhere, edges included
  }
}

namespace {

// Deepest reach (mm, > 0: into it) of the tool into the stock beyond the span over a program,
// independent of the planner's bounds: along every feed move (joint-space linear, a pose every
// 10 µm of travel near an edge) the cutter's signed distance (Cutter::signedDistance, tool axis
// vertical or through the cylinder's axis) on the stock's boundary beyond each edge, in the
// cross-section through the tool axis (where the nearest of its points lie): flat, the edge face
// down from Z = 0 and the top Z = 0 beyond; cylinder, the radial face at A = 0 (and H/R) down from
// R and the surface of radius R beyond it. Along each of these lines the deepest point is found
// by 64 samples and a golden-section search around the best.
struct Beyond {
  double worst = -kInf;
  Vec4d at = Vec4d::Zero();
  int line = 0;
};

template <class F>
double deepestOnLine(const F& f, double lo, double hi) {
  constexpr int n = 64;
  double best = -kInf, arg = lo;
  for (int k = 0; k <= n; ++k) {
    const double t = lo + (hi - lo) * k / n, v = f(t);
    if (v > best) {
      best = v;
      arg = t;
    }
  }
  double a = std::max(lo, arg - (hi - lo) / n), b = std::min(hi, arg + (hi - lo) / n);
  const double g = 0.6180339887498949;
  for (int it = 0; it < 40; ++it) {
    const double c = b - g * (b - a), d = a + g * (b - a), fc = f(c), fd = f(d);
    best = std::max({best, fc, fd});
    (fc > fd ? b : a) = fc > fd ? d : c;
  }
  return best;
}

Beyond beyondSpan(const gcode::MoveList& moves, const std::map<int, Cutter>& tools, double W,
                  double H, std::optional<double> R) {
  Beyond out;
  auto check = [&](const Cutter& c, const Vec4d& q, int line) {
    const double rc = c.radius();
    double worst = -kInf;
    if (!R) {
      const Vec3d tip(q[0], q[1], q[2]);
      const double d[4] = {q[0], W - q[0], q[1], H - q[1]};  // to each edge along its normal
      for (int e = 0; e < 4; ++e) {
        if (d[e] > rc + 0.01) continue;
        auto depth = [&](double o, double z) {  // at `o` mm beyond edge e, height z
          Vec3d p = tip;
          if (e == 0) p.x() = -o;
          if (e == 1) p.x() = W + o;
          if (e == 2) p.y() = -o;
          if (e == 3) p.y() = H + o;
          p.z() = z;
          return -c.signedDistance(p, tip);
        };
        worst = std::max(worst, deepestOnLine([&](double z) { return depth(0, z); },
                                              std::min(0.0, q[2] - 0.01), 0.0));
        worst = std::max(worst, deepestOnLine([&](double o) { return depth(o, 0); }, 0, rc));
      }
    } else {
      const double A = degToRad(q[3]), arc = H / *R;
      const Vec3d axis(0, -std::sin(A), std::cos(A)), tip = q[2] * axis + Vec3d(q[0], 0, 0);
      auto depth = [&](double rho, double phi) {
        return -c.signedDistance(Vec3d(q[0], -rho * std::sin(phi), rho * std::cos(phi)), tip, axis);
      };
      for (const double edge : {0.0, arc}) {
        if (std::abs(A - edge) * *R > 1.5 * rc + 0.01) continue;
        const double away = edge == 0 ? -1 : 1;  // the side of the stock beyond
        worst = std::max(worst, deepestOnLine([&](double rho) { return depth(rho, edge); },
                                              std::max(0.0, q[2] - rc), *R));
        worst = std::max(
            worst,
            deepestOnLine([&](double s) { return depth(*R, edge + away * s / *R); }, 0, 1.5 * rc));
      }
    }
    if (worst > out.worst) {
      out.worst = worst;
      out.at = q;
      out.line = line;
    }
  };
  for (const gcode::Move& m : moves) {
    if (m.kind == gcode::MoveKind::Rapid) continue;
    const Cutter& c = tools.at(m.tool);
    // Poses near an edge only: beyond reach the tool cannot touch the stock there.
    const Vec4d d = m.to - m.from;
    const double len = R ? std::hypot(std::hypot(d[0], d[2]), degToRad(d[3]) * *R)
                         : std::hypot(std::hypot(d[0], d[1]), d[2]);
    const int n = std::max(1, int(std::ceil(len / 0.01)));
    for (int k = 0; k <= n; ++k) {
      const Vec4d q = m.from + d * (double(k) / n);
      const double near = R ? std::min(degToRad(q[3]), H / *R - degToRad(q[3])) * *R
                            : std::min({q[0], W - q[0], q[1], H - q[1]});
      if (near > 1.5 * c.radius() + 0.01) continue;
      check(c, q, m.line);
    }
  }
  return out;
}

}  // namespace

// The program never reaches into the stock beyond the span (the issue: 84 µm into the uncut
// cylinder beyond the top and bottom rows along the whole width), for a black image cut to −D up
// to every edge: flat and cylinder, both pass directions, ball and non-ball cutters, both wraps,
// with roughing. Tolerance 0.25 µm: the planner's floor and its per-move lift are exact (to 1e-9
// mm, tests/relief/span_edge_test.cpp), so what is left is the post's rounding to 1e-4 mm and
// 1e-4° (≤ 0.09 µm of position, the signed distance moving by no more) and this check's sampling.
// 0.5 mm pixels on purpose: between grid samples the floor bends under a straight move, which the
// per-move lift must take out (without it: 134 µm on the flat with the ball, 3.1 µm on the
// cylinder with the flat end mill; without the floor at all 0.5 to 1.3 mm, and the exact wrap's
// ball kept off only by the part mesh's walls).
TEST(ReliefJob, ProgramNeverCutsTheStockBeyondTheSpan) {
  constexpr double kTol = 2.5e-4;
  struct Case {
    bool cylinder;
    const char* wrap;
    const char* dir;
    const char* tool;
    const char* rough;
  };
  const Case cases[] = {
      {true, "exact", "u", "ball:2", ""}, {true, "exact", "v", "ball:2", ""},
      {true, "paper", "u", "ball:2", ""}, {true, "exact", "v", "flat:2", ""},
      {false, "", "u", "ball:2", ""},     {false, "", "v", "ball:2", ""},
      {false, "", "u", "vee:3:90", ""},   {false, "", "v", "ball:2", "flat:4"},
  };
  for (const Case& k : cases) {
    ReliefJobOptions o = base();
    o.imagePath = blackImage(60, 40);  // 30 × 20 mm, 0.5 mm pixels
    o.depth = 1.5;
    o.stepover = 0.5;
    o.tool = k.tool;
    o.direction = k.dir;
    if (k.cylinder) {
      o.cylinderRadius = 10;
      o.wrap = k.wrap;
      o.inverseTime = true;
    }
    std::map<int, Cutter> tools{{1, Cutter::parse(k.tool)}};
    if (*k.rough) {
      o.roughTool = k.rough;
      o.stepdown = 0.6;
      o.allowance = 0.2;
      tools = {{1, Cutter::parse(k.rough)}, {2, Cutter::parse(k.tool)}};
    }
    o.outPath = tmp("beyond.ngc");
    runReliefJob(o);
    const gcode::MoveList moves = gcode::interpretFile(o.outPath);
    const std::string what = std::string(k.cylinder ? "cylinder " : "flat ") + k.wrap + " " +
                             k.dir + " " + k.tool + " " + k.rough;
    const Beyond b =
        beyondSpan(moves, tools, 30, 20, k.cylinder ? std::optional<double>(10) : std::nullopt);
    std::printf("%-32s deepest reach beyond the span %+.3f um (line %d)\n", what.c_str(),
                1e3 * b.worst, b.line);
    EXPECT_LE(b.worst, kTol) << what << " at line " << b.line << " (" << b.at.transpose() << ")";
    // Not held off either: the tool comes down to the stock's edge (touches it) somewhere.
    EXPECT_GE(b.worst, -1e-3) << what;
  }
}

TEST(ReliefJob, BadOptionsAreClearErrors) {
  ReliefJobOptions o = base();
  o.outPath = tmp("bad.ngc");
  o.cylinderRadius = 2;  // 20 mm of image > 2π·2
  EXPECT_THROW(runReliefJob(o), UsageError);
  o.cylinderRadius = 1.5;
  o.fullWrap = true;  // depth 2 > R
  EXPECT_THROW(runReliefJob(o), UsageError);
  o = base();
  o.outPath = tmp("bad.ngc");
  o.stepover = 0;
  EXPECT_THROW(runReliefJob(o), UsageError);
  o.stepover = 1;
  o.tool = "ball:-1";
  EXPECT_THROW(runReliefJob(o), InputError);
  o.tool = "ball:1";
  o.wrap = "tight";
  EXPECT_THROW(runReliefJob(o), UsageError);
  o.wrap = "exact";
  o.imagePath = tmp("nope.png");
  EXPECT_THROW(runReliefJob(o), InputError);
  std::FILE* f = std::fopen(tmp("bad.ngc").c_str(), "r");
  EXPECT_EQ(f, nullptr) << "no output on failure";
  if (f) std::fclose(f);
}
