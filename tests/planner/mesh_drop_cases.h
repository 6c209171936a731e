#pragma once
// Shared inputs of the batched mesh-drop tests (mesh_drop_batch_test.cpp on the CPU,
// planner_gpu_test.cpp on CUDA): a freeform height-field part with a slanted convex ridge and
// bumps, random query points with and without lower bounds, and a small liftOnMesh case (a ray
// grid, its sharp cells and raster passes sagging below the mesh drop).
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "core/height_map.h"
#include "core/mesh.h"
#include "planner/mesh_drop.h"
#include "planner/test_parts.h"

namespace voxcam::planner::testcases {

// z = f(x, y) over [0, 20] × [0, 16]: bumps and a ridge along y = 6 + 0.3·x.
inline double freeformTop(double x, double y) {
  const double ridge = -0.7 * std::abs(y - 6 - 0.3 * x);
  return 8 + ridge + 0.6 * std::sin(0.7 * x) * std::cos(0.5 * y) +
         1.5 * std::exp(-((x - 14) * (x - 14) + (y - 11) * (y - 11)) / 6);
}

// 2·res² top triangles (plus walls and bottom); the ridge crosses the cells, between vertices.
inline Mesh freeformPart(int res) {
  return heightFieldMesh(freeformTop, 0, 20, 0, 16, res, res, 0);
}

struct DropQueries {
  std::vector<double> xy, atLeast;
};

// n points over the part and a margin of 3 mm around it; bounds around the surface (some above
// it, some far below, some -inf).
inline DropQueries randomQueries(size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  DropQueries q;
  for (size_t k = 0; k < n; ++k) {
    const double x = -3 + 26 * u(rng), y = -3 + 22 * u(rng);
    q.xy.push_back(x);
    q.xy.push_back(y);
    const double r = u(rng);
    q.atLeast.push_back(r < 0.2 ? -HUGE_VAL
                                : freeformTop(std::clamp(x, 0.0, 20.0), std::clamp(y, 0.0, 16.0)) +
                                      4 * (r - 0.6));
  }
  return q;
}

struct LiftCase {
  HeightMap layout;
  std::vector<uint8_t> sharp;
  std::vector<std::vector<Vec3d>> passes;
};

// Rays every `spacing` mm over the part, the map heights from f at the rays; passes along x every
// 4 rays, a CL point on every other ray at the drop minus a wobble (so points are lifted and
// chords over the ridge sag), alternate passes reversed.
inline LiftCase liftCase(const MeshDrop& drop, double spacing) {
  LiftCase c;
  const int nx = int(20 / spacing) + 1, ny = int(16 / spacing) + 1;
  c.layout = HeightMap(Vec2d(0, 0), spacing, nx, ny);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const Vec2d p = c.layout.position(i, j);
      c.layout.at(i, j) = float(freeformTop(p.x(), p.y()));
    }
  c.sharp = sharpCells(c.layout, 0.005, drop.radius());
  for (int j = 2; j < ny - 2; j += 4) {
    std::vector<Vec3d> pass;
    for (int i = 2; i < nx - 2; i += 2) {
      const Vec2d p = c.layout.position(i, j);
      const double z = drop.dropZ(p.x(), p.y());
      pass.emplace_back(p.x(), p.y(), z - 0.02 * (1 + std::sin(1.3 * i + 0.7 * j)));
    }
    if ((j / 4) % 2) std::reverse(pass.begin(), pass.end());
    c.passes.push_back(std::move(pass));
  }
  return c;
}

}  // namespace voxcam::planner::testcases
