#pragma once
// Test helpers for the measurement tests: small closed meshes (box, UV sphere, capped cylinder
// about X; the generators follow planner/test_parts.cpp, which simulator tests cannot link), a
// Move-list builder, a simulate-then-measure harness, and the analytic accuracy cases with their
// checks (issue 6), shared by measure_accuracy_test (CPU) and measure_gpu_test (CUDA).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include "core/blank_spec.h"
#include "core/cutter.h"
#include "core/mesh.h"
#include "gcode/move.h"
#include "gcode/interpreter.h"
#include "simulator/measure.h"
#include "simulator/rotary_table.h"
#include "simulator/simulation.h"
#include "simulator/stock.h"

namespace voxcam::simulator::testutil {

inline Mesh boxMesh(const Aabb& b) {
  Mesh m;
  for (int k = 0; k < 8; ++k)
    m.vertices.emplace_back(k & 1 ? b.max.x() : b.min.x(), k & 2 ? b.max.y() : b.min.y(),
                            k & 4 ? b.max.z() : b.min.z());
  const int f[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                       {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : f) {
    m.triangles.emplace_back(q[0], q[1], q[2]);
    m.triangles.emplace_back(q[0], q[2], q[3]);
  }
  return m;
}

inline Mesh sphereMesh(const Vec3d& c, double r, int rings, int segments) {
  Mesh m;
  m.vertices.push_back(c + Vec3d(0, 0, r));
  for (int i = 1; i < rings; ++i) {
    const double th = kPi * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double ph = 2 * kPi * j / segments;
      m.vertices.push_back(
          c + r * Vec3d(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)));
    }
  }
  m.vertices.push_back(c - Vec3d(0, 0, r));
  const int south = int(m.vertices.size()) - 1;
  auto ring = [&](int i, int j) { return 1 + (i - 1) * segments + (j % segments); };
  for (int j = 0; j < segments; ++j) m.triangles.emplace_back(0, ring(1, j), ring(1, j + 1));
  for (int i = 1; i + 1 < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      m.triangles.emplace_back(ring(i, j), ring(i + 1, j), ring(i + 1, j + 1));
      m.triangles.emplace_back(ring(i, j), ring(i + 1, j + 1), ring(i, j + 1));
    }
  for (int j = 0; j < segments; ++j)
    m.triangles.emplace_back(south, ring(rings - 1, j + 1), ring(rings - 1, j));
  return m;
}

// Cylinder about X from x0 to x1, radius r, `segments` facets (vertices on the circle), capped.
inline Mesh cylinderXMesh(double x0, double x1, double r, int segments) {
  Mesh m;
  for (int e = 0; e < 2; ++e)
    for (int j = 0; j < segments; ++j) {
      const double ph = 2 * kPi * j / segments;
      m.vertices.emplace_back(e ? x1 : x0, r * std::cos(ph), r * std::sin(ph));
    }
  const int c0 = int(m.vertices.size());
  m.vertices.emplace_back(x0, 0, 0);
  m.vertices.emplace_back(x1, 0, 0);
  for (int j = 0; j < segments; ++j) {
    const int a0 = j, a1 = (j + 1) % segments, b0 = segments + j,
              b1 = segments + (j + 1) % segments;
    // Outward: the side's normal points away from the axis.
    m.triangles.emplace_back(a0, a1, b1);
    m.triangles.emplace_back(a0, b1, b0);
    m.triangles.emplace_back(c0, a1, a0);      // cap at x0, normal −x
    m.triangles.emplace_back(c0 + 1, b0, b1);  // cap at x1, normal +x
  }
  return m;
}

// Builds a Move list; the first motion carries fromUnknown like the interpreter's.
struct Program {
  gcode::MoveList moves;
  Vec4d pos = Vec4d(0, 0, 10, 0);
  int line = 1;
  int tool = 1;  // the tool number of the moves added next
  int add(gcode::MoveKind k, const Vec4d& to) {
    gcode::Move m;
    m.kind = k;
    m.from = pos;
    m.to = to;
    m.feed = 1000;
    m.tool = tool;
    m.line = ++line;
    m.fromUnknown = moves.empty();
    moves.push_back(m);
    pos = to;
    return m.line;
  }
  int rapid(double x, double y, double z, double a = 0) {
    return add(gcode::MoveKind::Rapid, Vec4d(x, y, z, a));
  }
  int feed(double x, double y, double z, double a = 0) {
    return add(gcode::MoveKind::Feed, Vec4d(x, y, z, a));
  }
  // XY arc (helix when z changes) about (cx, cy), G2 when cw.
  int arc(double x, double y, double z, double cx, double cy, bool cw) {
    gcode::Move m;
    m.kind = gcode::MoveKind::Arc;
    m.from = pos;
    m.to = Vec4d(x, y, z, pos[3]);
    m.center = Vec3d(cx, cy, pos[2]);
    m.plane = gcode::Plane::XY;
    m.cw = cw;
    m.feed = 1000;
    m.tool = tool;
    m.line = ++line;
    m.fromUnknown = moves.empty();
    moves.push_back(m);
    pos = m.to;
    return m.line;
  }
};

// Simulates `prog` with `tool` on `blank` (BLANK string) at `voxel` and keeps what measuring needs.
struct Cut {
  std::unique_ptr<Stock> stock;
  std::unique_ptr<Simulation> sim;
  std::map<int, Cutter> tools;
  BlankSpec blank;
  Mesh part;  // the Measurer keeps a reference
  std::unique_ptr<Measurer> measurer;

  Cut(const Program& prog, const std::string& tool, const std::string& blankStr, double voxel,
      const Mesh& partMesh, const MeasureOptions& mo = {})
      : Cut(prog, std::map<int, std::string>{{-1, tool}}, blankStr, voxel, partMesh, mo) {}
  // Several tools by number (Program::tool), e.g. a roughing flat and a finishing ball.
  Cut(const Program& prog, const std::map<int, std::string>& toolStrs, const std::string& blankStr,
      double voxel, const Mesh& partMesh, const MeasureOptions& mo = {})
      : part(partMesh) {
    blank = BlankSpec::parse(blankStr);
    stock = std::make_unique<Stock>(Stock::fromBlank(blankStr, voxel));
    for (const auto& [number, str] : toolStrs) tools.emplace(number, Cutter::parse(str));
    SimulationOptions so;
    so.backend = Backend::Cpu;
    so.progress = false;
    so.rotaryAxis = programRotaryAxis(prog.moves) == RotaryAxis::B ? 1 : 0;
    sim = std::make_unique<Simulation>(*stock, tools, so);
    sim->run(prog.moves);
    sim->finish();
    measurer = std::make_unique<Measurer>(*stock, sim->moves(), tools, blankSdf(blank), part, mo);
  }
};

// ---- The analytic accuracy cases (issue 6), each at a voxel size and a fraction-of-a-voxel
// offset of the program and part against the grid (the blank, hence the grid, stays put).

// Ball R finishing a flat floor at z = o with passes along X every s (y = o + k·s).
inline Program floorPasses(double o, double s, double zTip, int k0, int k1) {
  Program p;
  p.rapid(-3, o + k0 * s, 2);
  for (int k = k0; k <= k1; ++k) {
    const double y = o + k * s;
    p.rapid(-3, y, 2);
    p.feed(-3, y, zTip);
    p.feed(9.5, y, zTip);
    p.rapid(9.5, y, 2);
  }
  return p;
}

inline Mesh floorPart(double o) {
  Aabb b;
  b.extend(Vec3d(o, o, -1 + o));
  b.extend(Vec3d(6 + o, 6 + o, o));
  return boxMesh(b);
}

inline const char* const kFloorBlank = "box:-0.5,-0.5,-1.5,6.5,6.5,0.5";

// Analytic scallop of a ball R at stepover s on a flat floor: max and mean over a period.
// A B-axis program (B about Y, simulator/rotary_table.h): at B90 the tool faces the blank
// kBAxisBlank's +X side; the zigzag faces it 1 mm down (machine Z 3 is workpiece X 3), leaving
// bAxisPart() exactly; `plunge` adds a plunge 40 µm deeper at machine (1, 0.5) on line 19.
inline std::string bAxisFacingProgram(bool plunge) {
  std::string g = "G21 G90 G17\nG0 Z10 B90\nG0 X-7 Y-5\nG1 Z3 F600\n";
  for (int k = 0; k < 6; ++k) {
    const double y = -5 + 2 * k;
    g += "G1 Y" + std::to_string(y) + "\nG1 X" + (k % 2 ? "-7" : "7") + "\n";
  }
  if (plunge) g += "G0 Z10\nG0 X1 Y0.5\nG1 Z2.96\nG0 Z10\n";  // lines 17..20
  g += "M30\n";
  return g;
}
inline const char* const kBAxisBlank = "box:-4,-4,-4,4,4,4";
inline Program bAxisFacingMoves(bool plunge) {
  Program p;
  gcode::InterpreterOptions o;
  o.onWarning = [](const gcode::Diagnostic&) {};
  p.moves = gcode::interpretString(bAxisFacingProgram(plunge), o);
  return p;
}
inline Mesh bAxisPart() {
  Aabb b;
  b.extend(Vec3d(-4, -4, -4));
  b.extend(Vec3d(3, 4, 4));
  return boxMesh(b);
}

inline double scallopMax(double R, double s) { return R - std::sqrt(R * R - s * s / 4); }
inline double scallopMean(double R, double s) {
  const double u = s / 2;  // mean of R − √(R² − x²) over [0, u]
  const double integral = 0.5 * (u * std::sqrt(R * R - u * u) + R * R * std::asin(u / R));
  return R - integral / u;
}

// One case: what to simulate and measure. `Cut(c.prog, c.tool, c.blank, voxel, c.part, c.mo)`.
struct AccuracyCase {
  Program prog;
  std::string tool, blank;
  Mesh part;
  MeasureOptions mo;
  int plungeLine = -1;  // the plunge case's source line
};

// Ball 4 (R = 2) at stepover 0.6 on a floor.
constexpr double kScallopR = 2, kScallopS = 0.6;
inline AccuracyCase ballScallopCase(double voxel, double off) {
  const double o = off * voxel;
  AccuracyCase c{floorPasses(o, kScallopS, o, -1, 11), "ball:4", kFloorBlank, floorPart(o), {}};
  c.mo.scallopLimit = 0.05;
  return c;
}
inline void checkBallScallop(const Measurement& m, double voxel, double off, double* errMaxOut) {
  const double R = kScallopR, s = kScallopS, o = off * voxel;
  const double hMax = scallopMax(R, s), hMean = scallopMean(R, s);
  const double errMax = m.scallop.max - hMax, errMean = m.scallop.mean - hMean;
  std::printf(
      "ball scallop voxel %.2f offset %.2f: max %.6f (analytic %.6f, err %+.2e) "
      "mean %.6f (analytic %.6f, err %+.2e) gouge %.2e samples %zu\n",
      voxel, off, m.scallop.max, hMax, errMax, m.scallop.mean, hMean, errMean, m.gougeMax,
      m.samples.size());
  EXPECT_NEAR(m.scallop.max, hMax, std::max(0.1 * hMax, 0.03 * voxel));
  EXPECT_NEAR(m.scallop.mean, hMean, std::max(0.1 * hMean, 0.03 * voxel));
  EXPECT_LE(std::abs(errMax), m.uncertainty);
  EXPECT_LE(m.gougeMax, 0.02 * voxel);
  EXPECT_NEAR(m.uncertainty, (4.0 / 256 + 0.005 + 1e-4) * voxel, 1e-12);
  if (errMaxOut) *errMaxOut = std::abs(errMax);
  // Every floor sample against the analytic profile (distance to the nearest pass).
  double perSample = 0;
  for (const SurfaceSample& smp : m.samples) {
    if (smp.n.z() < 0.99) continue;
    const double u = std::remainder(smp.p.y() - o, s);
    perSample = std::max(perSample, std::abs(smp.deviation - (R - std::sqrt(R * R - u * u))));
  }
  EXPECT_LE(perSample, m.uncertainty) << "voxel " << voxel << " offset " << off;
}

// A 20 µm plunge of the ball 4 into a floor finished at stepover 0.3.
inline AccuracyCase plungeCase(double voxel, double off) {
  const double o = off * voxel;
  AccuracyCase c{floorPasses(o, 0.3, o, -1, 21), "ball:4", kFloorBlank, floorPart(o), {}};
  c.prog.rapid(3.3 + o, 2.2 + o, 1);
  c.plungeLine = c.prog.feed(3.3 + o, 2.2 + o, o - 0.02);
  c.prog.feed(3.3 + o, 2.2 + o, 1);
  c.mo.scallopLimit = 0.05;
  return c;
}
inline void checkPlunge(const Measurement& m, double voxel, double off, int plungeLine) {
  const double o = off * voxel;
  ASSERT_FALSE(m.gouges.empty()) << voxel << " " << off;
  const GougeRegion& g = m.gouges.front();
  std::printf(
      "plunge voxel %.2f offset %.2f: depth %.6f (err %+.2e) at (%.3f %.3f %.3f) "
      "lines %d.. exact %.6f confirmed %d regions %zu\n",
      voxel, off, g.depth, g.depth - 0.02, g.at.x(), g.at.y(), g.at.z(),
      g.lines.empty() ? -1 : g.lines[0], g.exactDepth, int(g.confirmed), m.gouges.size());
  EXPECT_NEAR(g.depth, 0.02, 0.002);
  EXPECT_LE(std::abs(g.depth - 0.02), m.uncertainty);
  EXPECT_EQ(m.gouges.size(), 1u);
  ASSERT_FALSE(g.lines.empty());
  EXPECT_EQ(g.lines.front(), plungeLine);
  EXPECT_NEAR(g.at.x(), 3.3 + o, voxel);
  EXPECT_NEAR(g.at.y(), 2.2 + o, voxel);
  EXPECT_TRUE(g.confirmed);
  EXPECT_NEAR(g.exactDepth, 0.02, m.uncertainty);
  // Dimple of a ball R = 2 sunk d = 0.02: radius √(2Rd − d²) ≈ 0.283 mm.
  const double rd = std::sqrt(2 * 2 * 0.02 - 0.0004);
  EXPECT_NEAR(g.area, kPi * rd * rd, 0.25 * kPi * rd * rd);
}

// Roughing with a flat 4 that leaves 0.3 mm over the floor.
inline AccuracyCase allowanceCase(double voxel, double off) {
  const double o = off * voxel;
  AccuracyCase c{{}, "flat:4", kFloorBlank, floorPart(o), {}};
  c.prog.rapid(-3, o - 2, 2);
  for (int k = -1; k <= 4; ++k) {
    const double y = o + 2 * k;
    c.prog.rapid(-3, y, 2);
    c.prog.feed(-3, y, o + 0.3);
    c.prog.feed(9.5, y, o + 0.3);
    c.prog.rapid(9.5, y, 2);
  }
  c.mo.scallopLimit = 0.02;
  return c;
}
inline void checkAllowance(const Measurement& m, double voxel, double off) {
  double lo = 1e9, hi = -1e9;
  for (const SurfaceSample& smp : m.samples)
    if (smp.n.z() > 0.99) {
      lo = std::min(lo, smp.deviation);
      hi = std::max(hi, smp.deviation);
    }
  std::printf("allowance voxel %.2f offset %.2f: floor residual %.6f .. %.6f\n", voxel, off, lo,
              hi);
  EXPECT_NEAR(lo, 0.3, 0.005);
  EXPECT_NEAR(hi, 0.3, 0.005);
  EXPECT_LE(std::max(std::abs(lo - 0.3), std::abs(hi - 0.3)), m.uncertainty);
  EXPECT_EQ(m.gougeMax, 0.0);
}

// A ball R on the offset of a sphere: centre paths on the sphere of radius Rs + R + δ in chords
// whose sagitta stays below δ/2, so the tool never comes closer than Rs + δ/2 to the centre; the
// faceted part lies inside Rs. No gouge exists; a staircase reading would invent some.
inline AccuracyCase sphereCase(double voxel, double off) {
  const double Rs = 2.0, R = 1.0, delta = 0.002;
  const double o = off * voxel;
  const Vec3d c(3 + o, 3 + o, o);
  const double rho = Rs + R + delta;
  AccuracyCase ac{{}, "ball:2", "box:0,0,-3,6,6,3", sphereMesh(c, Rs, 24, 48), {}};
  Program& prog = ac.prog;
  prog.rapid(c.x() - rho, c.y(), 4.5);
  for (double y = -rho + 0.125; y < rho; y += 0.25) {
    const double rl = std::sqrt(rho * rho - y * y);  // centre circle of this row
    const double dth = 2 * std::acos(1 - 0.5 * delta / rl);
    const int n = int(std::ceil(kPi / dth));
    prog.rapid(c.x() - rl, c.y() + y, 4.5);
    for (int i = 0; i <= n; ++i) {
      const double th = kPi * i / n;  // from −x over the top to +x
      prog.feed(c.x() - rl * std::cos(th), c.y() + y, c.z() + rl * std::sin(th) - R);
    }
    prog.rapid(c.x() + rl, c.y() + y, 4.5);
  }
  ac.mo.refineGouges = 8;
  return ac;
}
inline void checkSphere(const Measurement& m, double voxel, double off) {
  double minTop = 1e9;
  for (const SurfaceSample& smp : m.samples)
    if (smp.n.z() > 0.3) minTop = std::min(minTop, smp.deviation);
  std::printf(
      "sphere voxel %.2f offset %.2f: max gouge %.2e, min deviation on the top %.2e, "
      "regions %zu samples %zu\n",
      voxel, off, m.gougeMax, minTop, m.gouges.size(), m.samples.size());
  EXPECT_LE(m.gougeMax, 0.02 * voxel);
  EXPECT_GE(minTop, -0.02 * voxel);
}

// 4-axis: a ball R rolls around a cylinder of radius Rc (A 0 → 360° at tip radius Rc), passes
// every s along X. The swept tube leaves R − √(R² − s²/4) between passes, like a floor; the
// faceted part (vertices on Rc) adds up to its sagitta Rc(1 − cos(π/N)) at facet centres.
constexpr double kCylRc = 3, kCylR = 1, kCylS = 0.5, kCylL = 3;
constexpr int kCylN = 180;
inline AccuracyCase fourAxisCase(double voxel, double off) {
  const double o = off * voxel;
  AccuracyCase c{{}, "ball:2", "cyl:-1.5,4.5,3.3", cylinderXMesh(o, o + kCylL, kCylRc, kCylN), {}};
  c.prog.rapid(o - 2 * kCylS, 0, 5, 0);
  for (int k = -2; k * kCylS <= kCylL + 2 * kCylS; ++k) {
    const double x = o + k * kCylS;
    c.prog.rapid(x, 0, 5, 0);
    c.prog.feed(x, 0, kCylRc, 0);
    for (int a = 30; a <= 360; a += 30) c.prog.feed(x, 0, kCylRc, a);
    c.prog.rapid(x, 0, 5, 360);
    c.prog.rapid(x, 0, 5, 0);
  }
  c.mo.scallopLimit = 0.1;
  return c;
}
inline void checkFourAxis(const Measurement& m, double voxel, double off) {
  const double o = off * voxel;
  const double sag = kCylRc * (1 - std::cos(kPi / kCylN));
  const double hMax = scallopMax(kCylR, kCylS);
  // The scallop on the side, away from the caps by a stepover.
  double maxSide = 0;
  for (const SurfaceSample& smp : m.samples)
    if (std::abs(smp.n.x()) < 0.01 && smp.p.x() > o + kCylS && smp.p.x() < o + kCylL - kCylS)
      maxSide = std::max(maxSide, smp.deviation);
  std::printf(
      "4-axis voxel %.2f offset %.2f: scallop max %.6f (analytic %.6f .. %.6f), side "
      "sample max %.6f, gouge %.2e\n",
      voxel, off, m.scallop.max, hMax, hMax + sag, maxSide, m.gougeMax);
  EXPECT_GE(m.scallop.max, hMax - m.uncertainty);
  EXPECT_LE(m.scallop.max, hMax + sag + m.uncertainty);
  EXPECT_NEAR(m.scallop.max, hMax, std::max(0.1 * hMax, 0.03 * voxel));
  EXPECT_LE(m.gougeMax, 0.02 * voxel);
}

}  // namespace voxcam::simulator::testutil
