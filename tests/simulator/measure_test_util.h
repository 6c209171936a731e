#pragma once
// Test helpers for the measurement tests: small closed meshes (box, UV sphere, capped cylinder
// about X; the generators follow planner/test_parts.cpp, which simulator tests cannot link), a
// Move-list builder and a simulate-then-measure harness.
#include <cmath>
#include <map>
#include <memory>
#include <string>

#include "core/blank_spec.h"
#include "core/cutter.h"
#include "core/mesh.h"
#include "gcode/move.h"
#include "simulator/measure.h"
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
    sim = std::make_unique<Simulation>(*stock, tools, so);
    sim->run(prog.moves);
    sim->finish();
    measurer = std::make_unique<Measurer>(*stock, sim->moves(), tools, blankSdf(blank), part, mo);
  }
};

}  // namespace voxcam::simulator::testutil
