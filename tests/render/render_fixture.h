#pragma once
// Test scenes for render/: a verify-style result directory built without `voxcam verify`
// (simulator/verify_job.h's file formats): simulate the program (simulate_job.h writes
// metrics.json + stock.vxs), sample the part's surface, measure each sample's deviation by a ray
// along its normal through the cut stock, and write deviation.bin and the verify keys of
// metrics.json (inputs, gouge, residual, scallop, uncut, checks, verdict, histogram).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "core/mesh.h"
#include "gcode/interpreter.h"
#include "render/scene_build.h"
#include "simulator/simulate_job.h"
#include "simulator/stock_io.h"
#include "tests/common/temp_dir.h"

namespace voxcam::render::testing {

namespace fs = std::filesystem;

using ::voxcam::tests::TempDir;

inline Mesh boxMesh(const Vec3d& lo, const Vec3d& hi) {
  Mesh m;
  for (int i = 0; i < 8; ++i)
    m.vertices.push_back(
        Vec3d(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z()));
  const int q[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                       {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : q) {
    m.triangles.emplace_back(f[0], f[1], f[2]);
    m.triangles.emplace_back(f[0], f[2], f[3]);
  }
  return m;
}

// Closed cylinder about X (n segments), outward.
inline Mesh cylinderMeshX(double x0, double x1, double r, int n) {
  Mesh m;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * kPi * i / n;
    m.vertices.push_back(Vec3d(x0, r * std::cos(a), r * std::sin(a)));
    m.vertices.push_back(Vec3d(x1, r * std::cos(a), r * std::sin(a)));
  }
  const int c0 = int(m.vertices.size()), c1 = c0 + 1;
  m.vertices.push_back(Vec3d(x0, 0, 0));
  m.vertices.push_back(Vec3d(x1, 0, 0));
  for (int i = 0; i < n; ++i) {
    const int a0 = 2 * i, a1 = 2 * i + 1, b0 = 2 * ((i + 1) % n), b1 = b0 + 1;
    m.triangles.emplace_back(a0, b0, b1);
    m.triangles.emplace_back(a0, b1, a1);
    m.triangles.emplace_back(c0, b0, a0);
    m.triangles.emplace_back(c1, a1, b1);
  }
  return m;
}

struct SceneSpec {
  std::string blank;
  Mesh part;
  std::string program;  // G-code text
  std::string tool;
  double voxel = 0.2;
  double gougeLimit = 0.05, scallopLimit = 0.1, residualLimit = 0.5;
  double sampleSpacing = 0.25;  // mm between part-surface samples
};

// Writes DIR/{part.stl, prog.ngc, metrics.json, stock.vxs, deviation.bin}; returns the metrics.
inline nlohmann::json makeResultDir(const fs::path& dir, const SceneSpec& s) {
  fs::create_directories(dir);
  const std::string partPath = (dir / "part.stl").string(), progPath = (dir / "prog.ngc").string();
  saveStl(s.part, partPath);
  {
    std::ofstream f(progPath);
    f << s.program;
  }
  simulator::SimulateJobOptions o;
  o.gcodePath = progPath;
  o.blank = s.blank;
  o.tools = {s.tool};
  o.voxel = s.voxel;
  o.outDir = dir.string();
  o.backend = Backend::Cpu;
  o.progress = false;
  o.writeStl = false;
  nlohmann::json m = simulator::runSimulateJob(o);
  const simulator::Stock stock = simulator::loadStock((dir / "stock.vxs").string());

  gcode::Interpreter interp;
  gcode::MoveCollector moves;
  std::istringstream in(s.program);
  interp.run(in, progPath, moves);

  // Part-surface samples on a barycentric grid per triangle.
  std::vector<DeviationSample> samples;
  for (size_t t = 0; t < s.part.size(); ++t) {
    const Vec3d a = s.part.corner(t, 0), b = s.part.corner(t, 1), c = s.part.corner(t, 2);
    const Vec3d n = (b - a).cross(c - a).normalized();
    const int k =
        std::max(1, int(std::ceil(std::max((b - a).norm(), (c - a).norm()) / s.sampleSpacing)));
    for (int i = 0; i <= k; ++i)
      for (int j = 0; i + j <= k; ++j) {
        // Pulled 2 % towards the centroid: points on the part's edges lie on the stock's own
        // faces, where a ray along the face would graze the 128 level.
        const Vec3d g = (a + b + c) / 3.0;
        const Vec3d p = g + 0.98 * (a + (b - a) * (double(i) / k) + (c - a) * (double(j) / k) - g);
        const double reach = 3.0;
        const auto hit = stock.raycast(p + n * reach, -n, 2 * reach);
        const double dev = hit ? reach - *hit : 0.0;
        const Vec3d q = p + n * (dev - 0.5 * s.voxel);
        const Vec3i ijk =
            ((q - stock.spec().origin) / stock.spec().voxel).array().round().cast<int>();
        const uint32_t mv = stock.moveAt(ijk.x(), ijk.y(), ijk.z());
        DeviationSample d{};
        for (int e = 0; e < 3; ++e) d.p[e] = float(p[e]), d.n[e] = float(n[e]);
        d.deviation = float(dev);
        d.line = mv < moves.moves.size() ? moves.moves[mv].line : 0;
        samples.push_back(d);
      }
  }
  writeDeviationFile((dir / "deviation.bin").string(), samples);

  double maxGouge = 0, maxRes = 0, sumRes = 0;
  int gouges = 0;
  const DeviationSample* worst = nullptr;
  for (const auto& d : samples) {
    if (d.deviation < -s.gougeLimit) {
      ++gouges;
      if (-d.deviation > maxGouge) maxGouge = -d.deviation, worst = &d;
    }
    maxRes = std::max(maxRes, double(d.deviation));
    sumRes += std::max(0.0, double(d.deviation));
  }
  nlohmann::json worstList = nlohmann::json::array();
  if (worst)
    worstList.push_back({{"depth_mm", maxGouge},
                         {"at", {worst->p[0], worst->p[1], worst->p[2]}},
                         {"lines", {worst->line}}});
  m["inputs"] = {{"gcode", fs::absolute(progPath).string()},
                 {"part", fs::absolute(partPath).string()},
                 {"blank", s.blank},
                 {"tools", {s.tool}},
                 {"units_in", "mm"}};
  m["uncertainty_mm"] = 0.5 * s.voxel;
  m["gouge"] = {
      {"max_depth_mm", maxGouge}, {"volume_mm3", 0.0}, {"count", gouges}, {"worst", worstList}};
  m["residual"] = {{"max_mm", maxRes},
                   {"mean_mm", sumRes / std::max<size_t>(1, samples.size())},
                   {"p95_mm", maxRes},
                   {"volume_mm3", 0.0}};
  m["scallop"] = {{"max_mm", 0.0}, {"mean_mm", 0.0}, {"p95_mm", 0.0}};
  m["uncut"] = {{"area_mm2", 0.0}, {"max_mm", maxRes}};
  m["checks"] = {
      {{"name", "max_gouge"},
       {"limit", s.gougeLimit},
       {"value", maxGouge},
       {"pass", maxGouge <= s.gougeLimit}},
      {{"name", "max_scallop"}, {"limit", s.scallopLimit}, {"value", 0.0}, {"pass", true}},
      {{"name", "max_residual"},
       {"limit", s.residualLimit},
       {"value", maxRes},
       {"pass", maxRes <= s.residualLimit}}};
  m["verdict"] = maxGouge <= s.gougeLimit && maxRes <= s.residualLimit ? "pass" : "fail";
  const double hmin = -1.0, bin = 0.1;
  std::vector<int> counts(40, 0);
  for (const auto& d : samples)
    ++counts[size_t(std::clamp(int(std::floor((d.deviation - hmin) / bin)), 0, 39))];
  m["deviation_histogram"] = {{"min_mm", hmin}, {"bin_mm", bin}, {"counts", counts}};
  std::ofstream((dir / "metrics.json").string()) << m.dump(2) << "\n";
  return m;
}

// The floor scene: box stock 20×14×6 (top at Z 0), part = the block below Z −2. A flat:4 faces
// Y 0..10 to Z −2 (finished floor: green), Y > 10 stays at Z 0 (residual: blue), and a plunge
// to Z −2.6 at (15, 4) gouges the floor (red) on line 15.
inline SceneSpec floorScene() {
  SceneSpec s;
  s.blank = "box:0,0,-6,20,14,0";
  s.part = boxMesh(Vec3d(0, 0, -6), Vec3d(20, 14, -2));
  s.tool = "flat:4";
  s.program =
      "(floor scene)\n"  // 1
      "G21 G90 G17\n"    // 2
      "G0 Z5\n"          // 3
      "G0 X-3 Y0.5\n"    // 4
      "G1 Z-2 F600\n"    // 5
      "G1 X23\n"         // 6
      "G1 Y3.5\n"        // 7
      "G1 X-3\n"         // 8
      "G1 Y6.5\n"        // 9
      "G1 X23\n"         // 10
      "G1 Y8\n"          // 11
      "G1 X-3\n"         // 12
      "G0 Z5\n"          // 13
      "G0 X15 Y4\n"      // 14
      "G1 Z-2.6 F200\n"  // 15 the gouge
      "G0 Z5\n"          // 16
      "M30\n";
  return s;
}

}  // namespace voxcam::render::testing
