// voxcam_render_bench: time one off-screen render of a synthetic stock-like mesh (a closed slab
// with a wavy top, per-vertex deviation colours) at a given size, per supersampling factor.
// Usage: voxcam_render_bench [TRIANGLES (default 5000000)] [WxH (default 1920x1080)] [-o OUT.png]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>

#include "core/errors.h"
#include "core/mesh.h"
#include "render/color_map.h"
#include "render/renderer.h"
#include "render/scene_build.h"

using namespace voxcam;
using namespace voxcam::render;

namespace {

// A closed slab like a cut stock: a wavy top (per-vertex deviation colours) over a flat bottom of
// the same resolution, joined by side walls; `triangles` in all, outward.
RenderMesh wavySlab(size_t triangles) {
  const int n = std::max(2, int(std::sqrt(double(triangles) / 4)) + 1);  // vertices per side
  RenderMesh m;
  const size_t nv = size_t(n) * n;
  m.positions.resize(2 * nv * 3);
  m.normals.resize(2 * nv * 3);
  m.colors.resize(2 * nv * 4);
  const double size = 100.0, h = size / (n - 1);
  DeviationScale s{0.005, 0.02, 0.2, 0.5};
  for (int layer = 0; layer < 2; ++layer)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const double x = i * h, y = j * h;
        double z = -20, nx = 0, ny = 0, nz = -1;
        if (layer == 0) {
          z = 2 * std::sin(x * 0.3) * std::cos(y * 0.2);
          const double dzx = 0.6 * std::cos(x * 0.3) * std::cos(y * 0.2);
          const double dzy = -0.4 * std::sin(x * 0.3) * std::sin(y * 0.2);
          const double len = std::sqrt(dzx * dzx + dzy * dzy + 1);
          nx = -dzx / len, ny = -dzy / len, nz = 1 / len;
        }
        const size_t v = layer * nv + size_t(j) * n + i;
        m.positions[3 * v] = float(x), m.positions[3 * v + 1] = float(y);
        m.positions[3 * v + 2] = float(z);
        m.normals[3 * v] = float(nx), m.normals[3 * v + 1] = float(ny);
        m.normals[3 * v + 2] = float(nz);
        const Rgba c = deviationColor(0.3 * std::sin(x * 0.05 + y * 0.03), s);
        std::memcpy(&m.colors[4 * v], c.data(), 4);
      }
  m.indices.reserve(size_t(n - 1) * (n - 1) * 12 + size_t(n) * 24);
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const uint32_t a = uint32_t(j * n + i), b = a + 1, c = a + uint32_t(n), d = c + 1;
      m.indices.insert(m.indices.end(), {a, b, d, a, d, c});  // top, up
      const uint32_t o = uint32_t(nv);
      m.indices.insert(m.indices.end(), {o + a, o + d, o + b, o + a, o + c, o + d});  // bottom
    }
  auto wall = [&](uint32_t t0, uint32_t t1) {  // top edge t0 -> t1, outward on the right
    const uint32_t b0 = t0 + uint32_t(nv), b1 = t1 + uint32_t(nv);
    m.indices.insert(m.indices.end(), {t0, b0, b1, t0, b1, t1});
  };
  for (int i = 0; i + 1 < n; ++i) {
    wall(uint32_t(i), uint32_t(i + 1));                              // y = 0
    wall(uint32_t((n - 1) * n + i + 1), uint32_t((n - 1) * n + i));  // y = max
    wall(uint32_t((i + 1) * n), uint32_t(i * n));                    // x = 0
    wall(uint32_t(i * n + n - 1), uint32_t((i + 1) * n + n - 1));    // x = max
  }
  return m;
}

// CPU seconds of the whole process (all threads, llvmpipe's included): on a shared machine the
// wall time depends on the load, the CPU time much less.
double cpuSeconds() { return double(std::clock()) / CLOCKS_PER_SEC; }

double seconds(std::chrono::steady_clock::time_point a) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
}

}  // namespace

int main(int argc, char** argv) {
  try {
    size_t tris = 5000000;
    std::string size = "1920x1080", out;
    int pos = 0;
    for (int i = 1; i < argc; ++i) {
      if (std::strcmp(argv[i], "-o") == 0 && i + 1 < argc) {
        out = argv[++i];
      } else if (pos++ == 0) {
        tris = size_t(std::atof(argv[i]));
      } else {
        size = argv[i];
      }
    }
    const auto [w, h] = parseSize(size);
    auto t = std::chrono::steady_clock::now();
    Scene scene;
    scene.meshes.push_back(wavySlab(tris));
    const double buildS = seconds(t);
    t = std::chrono::steady_clock::now();
    Renderer r;
    const double ctxS = seconds(t);
    const Camera cam = frameView(parseView("iso"), scene.bounds(), double(w) / h);
    std::printf("renderer: %s\n", r.glRenderer().c_str());
    std::printf("mesh: %zu triangles, %zu vertices (built in %.2f s); context %.3f s\n",
                scene.meshes[0].triangleCount(), scene.meshes[0].vertexCount(), buildS, ctxS);
    std::printf(
        "| image | supersample | first s | median of 3 s (wall) | CPU s per render (all threads) "
        "|\n|---|---|---|---|---|\n");
    const char* dec = std::getenv("VOXCAM_DECIMATE");  // fraction, 0 = off (experiments)
    for (int ss : {1, 2}) {
      RenderOptions o;
      o.width = w, o.height = h, o.supersample = ss;
      if (dec) o.decimateAbove = std::atof(dec);
      if (const char* cp = std::getenv("VOXCAM_CLUSTER_PX")) o.clusterPixels = std::atof(cp);
      t = std::chrono::steady_clock::now();
      cv::Mat img = r.render(scene, cam, o);
      const double first = seconds(t);
      double times[3];
      const double c0 = cpuSeconds();
      for (double& x : times) {
        t = std::chrono::steady_clock::now();
        img = r.render(scene, cam, o);
        x = seconds(t);
      }
      std::sort(times, times + 3);
      const double cpu = (cpuSeconds() - c0) / 3;
      std::printf("| %dx%d | %d | %.3f | %.3f | %.3f |\n", w, h, ss, first, times[1], cpu);
      if (!out.empty() && ss == 2) writePng(img, out);
    }
    if (std::getenv("VOXCAM_BENCH_DEVIATION")) {
      // Deviation colouring cost: signed distance of every vertex to a 20k-triangle part.
      Mesh part;
      const int n = 100;
      for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) part.vertices.push_back(Vec3d(i, j, 1.0 * std::sin(i * 0.1)));
      const int base = int(part.vertices.size());
      for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) part.vertices.push_back(Vec3d(i, j, -10));
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          const int a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
          part.triangles.emplace_back(a, b, d), part.triangles.emplace_back(a, d, c);
          part.triangles.emplace_back(base + a, base + d, base + b);
          part.triangles.emplace_back(base + a, base + c, base + d);
        }
      for (int i = 0; i < n; ++i) {  // side walls
        auto wall = [&](int t0, int t1) {
          part.triangles.emplace_back(t0, t1, base + t1),
              part.triangles.emplace_back(t0, base + t1, base + t0);
        };
        wall(i + 1, i);                                // y = 0
        wall(n * (n + 1) + i, n * (n + 1) + i + 1);    // y = n
        wall(i * (n + 1), (i + 1) * (n + 1));          // x = 0
        wall((i + 1) * (n + 1) + n, i * (n + 1) + n);  // x = n
      }
      t = std::chrono::steady_clock::now();
      const double c0 = cpuSeconds();
      const auto dev = vertexDeviation(scene.meshes[0], part);
      std::printf("vertexDeviation: %zu vertices vs %zu-triangle part: %.3f s wall, %.3f s CPU\n",
                  dev.size(), part.size(), seconds(t), cpuSeconds() - c0);
    }
    return 0;
  } catch (const voxcam::Error& e) {
    std::fprintf(stderr, "%s\n", e.line().c_str());
    return e.exitCode();
  }
}
