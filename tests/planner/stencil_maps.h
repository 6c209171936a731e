#pragma once
// A height map for the host stencils' fast-path tests (sharpCells, guardSteepJumps): smooth
// bends, a vertical wall, a convex ridge along a slanted line, a cone, a flat of ±0 beside air
// (ties between equal neighbours), and holes of air, some at the edges.
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "core/height_map.h"

namespace voxcam::planner::testcases {

inline HeightMap mixedTopMap(int nx = 157, int ny = 131, double s = 0.1, unsigned seed = 7) {
  HeightMap top(Vec2d(0, 0), s, nx, ny);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const double x = i * s, y = j * s;
      double z = 5 + 1.2 * std::sin(x / 1.3) * std::cos(y / 0.9) + 0.002 * u(rng);
      if (x > 8) z += 3;                         // a vertical wall
      z -= 0.4 * std::abs(y - 0.37 * x - 4.05);  // a convex ridge along a slanted line
      const double rc = std::hypot(x - 11, y - 8);
      if (rc < 1.5) z += 4 * (1.5 - rc);  // a cone
      top.at(i, j) = float(z);
      if (x < 2 && y < 2) top.at(i, j) = (i + 2 * j) % 3 ? 0.0f : -0.0f;  // a flat of ±0
    }
  for (int k = 0; k < 40; ++k) {
    const int ci = int(u(rng) * nx), cj = int(u(rng) * ny), r = 1 + int(u(rng) * 4);
    for (int j = std::max(0, cj - r); j <= std::min(ny - 1, cj + r); ++j)
      for (int i = std::max(0, ci - r); i <= std::min(nx - 1, ci + r); ++i)
        top.at(i, j) = std::numeric_limits<float>::quiet_NaN();
  }
  for (int j = 5; j < 9; ++j)  // air inside the ±0 flat
    for (int i = 5; i < 9; ++i) top.at(i, j) = std::numeric_limits<float>::quiet_NaN();
  return top;
}

}  // namespace voxcam::planner::testcases
