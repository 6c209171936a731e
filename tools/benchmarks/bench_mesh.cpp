// Mesh loading (assimp + welding) and checking (edges, CGAL self-intersections) on the largest
// STL of the corpus, and the CGAL reference queries: triangles and queries per second.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <random>

#include "core/mesh.h"
#include "core/mesh_check.h"
#include "core/mesh_query.h"
#include "tools/benchmarks/bench.h"

namespace {

namespace fs = std::filesystem;

// $VOXCAM_CORPUS, else the shared corpus beside the source tree; empty when absent.
fs::path corpusStlDir() {
  if (const char* env = std::getenv("VOXCAM_CORPUS")) return fs::path(env) / "stl";
#ifdef VOXCAM_SOURCE_DIR
  return fs::path(VOXCAM_SOURCE_DIR) / ".." / "shared" / "corpus" / "stl";
#else
  return {};
#endif
}

std::string largestStl() {
  std::error_code ec;
  const fs::path dir = corpusStlDir();
  if (dir.empty() || !fs::is_directory(dir, ec)) return {};
  fs::path best;
  uintmax_t bestSize = 0;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.path().extension() != ".stl") continue;
    const uintmax_t s = e.file_size(ec);
    if (!ec && s > bestSize) bestSize = s, best = e.path();
  }
  return best.string();
}

}  // namespace

VOXCAM_BENCH("mesh/load+check largest corpus STL") {
  voxcam::bench::BenchResult r;
  const std::string path = largestStl();
  if (path.empty()) {
    r.skipped = true;
    r.note = "corpus absent (set VOXCAM_CORPUS)";
    return r;
  }
  voxcam::Mesh mesh;
  const double load = voxcam::bench::timeMedian([&] { mesh = voxcam::loadMesh(path); }, 5);
  voxcam::MeshReport report;
  const double check = voxcam::bench::timeMedian([&] { report = voxcam::checkMesh(mesh); }, 5);
  const double n = double(mesh.size());
  r.seconds = load + check;
  r.metrics = {{"triangles", n},
               {"load tri/s", n / load},
               {"check tri/s", n / check},
               {"load+check tri/s", n / (load + check)}};
  r.note = fs::path(path).filename().string() + (report.valid() ? ", valid" : ", not valid");
  return r;
}

VOXCAM_BENCH("mesh/query signed distance, icosphere 20k tri") {
  voxcam::bench::BenchResult r;
  // Icosphere level 5 (20480 triangles), built here so the case needs no corpus.
  voxcam::Mesh m;
  {
    const double t = (1 + std::sqrt(5.0)) / 2;
    const double v[12][3] = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                             {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                             {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
    for (const auto& p : v) m.vertices.push_back(voxcam::Vec3d(p[0], p[1], p[2]).normalized());
    const int f[20][3] = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                          {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                          {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                          {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
    for (const auto& tri : f) m.triangles.emplace_back(tri[0], tri[1], tri[2]);
    for (int l = 0; l < 5; ++l) {
      std::vector<Eigen::Vector3i> next;
      for (const auto& tri : m.triangles) {
        int mid[3];
        for (int k = 0; k < 3; ++k) {
          m.vertices.push_back((m.vertices[tri[k]] + m.vertices[tri[(k + 1) % 3]]).normalized());
          mid[k] = int(m.vertices.size()) - 1;
        }
        next.emplace_back(tri[0], mid[0], mid[2]);
        next.emplace_back(tri[1], mid[1], mid[0]);
        next.emplace_back(tri[2], mid[2], mid[1]);
        next.emplace_back(mid[0], mid[1], mid[2]);
      }
      m.triangles = std::move(next);
    }
    voxcam::mergeVertices(m, 1e-12);
  }
  std::unique_ptr<voxcam::MeshQuery> q;
  const double build =
      voxcam::bench::timeMedian([&] { q = std::make_unique<voxcam::MeshQuery>(m); }, 3);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  std::vector<voxcam::Vec3d> pts(20000);
  for (auto& p : pts) p = voxcam::Vec3d(u(rng), u(rng), u(rng));
  double sink = 0;
  r.seconds = voxcam::bench::timeMedian(
      [&] {
        for (const auto& p : pts) sink += q->signedDistance(p);
      },
      3);
  r.metrics = {{"triangles", double(m.size())},
               {"build s", build},
               {"queries/s (1 thread)", double(pts.size()) / r.seconds}};
  r.note = sink == 0 ? "?" : "unsigned distance + 3-ray parity";
  return r;
}
