#pragma once
// Meshes with known measures for the mesh tests, and STL writers that do not go through the code
// under test (ASCII, and binary with a chosen header) so that loading is checked independently.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include "core/mesh.h"
#include "tests/common/temp_dir.h"

namespace voxcam::testing {

// Unit cube [0,1]^3, 12 outward triangles, 8 vertices.
inline Mesh unitCube(const Vec3d& offset = Vec3d::Zero()) {
  Mesh m;
  for (int i = 0; i < 8; ++i)
    m.vertices.push_back(Vec3d(i & 1, (i >> 1) & 1, (i >> 2) & 1) + offset);
  const int q[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                       {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : q) {
    m.triangles.emplace_back(f[0], f[1], f[2]);
    m.triangles.emplace_back(f[0], f[2], f[3]);
  }
  return m;
}

// Icosphere of radius r: the icosahedron subdivided `levels` times, vertices on the sphere.
inline Mesh icosphere(double r, int levels) {
  Mesh m;
  const double t = (1 + std::sqrt(5.0)) / 2;
  const double v[12][3] = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                           {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                           {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (const auto& p : v) m.vertices.push_back(Vec3d(p[0], p[1], p[2]).normalized() * r);
  const int f[20][3] = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                        {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                        {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                        {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (const auto& tri : f) m.triangles.emplace_back(tri[0], tri[1], tri[2]);
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      m.vertices.push_back((m.vertices[a] + m.vertices[b]).normalized() * r);
      const int id = static_cast<int>(m.vertices.size()) - 1;
      mid[key] = id;
      return id;
    };
    std::vector<Eigen::Vector3i> next;
    for (const auto& tri : m.triangles) {
      const int a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]),
                c = midpoint(tri[2], tri[0]);
      next.emplace_back(tri[0], a, c);
      next.emplace_back(tri[1], b, a);
      next.emplace_back(tri[2], c, b);
      next.emplace_back(a, b, c);
    }
    m.triangles = std::move(next);
  }
  return m;
}

// Coordinates rounded to float, as every STL stores them: both encodings then carry the same
// numbers and the comparison of binary and ASCII loads is exact.
inline Mesh roundedToFloat(Mesh m) {
  for (auto& p : m.vertices) p = p.cast<float>().cast<double>();
  return m;
}

inline void writeAsciiStl(const Mesh& m, const std::string& path, const char* nanAt = nullptr) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  std::fprintf(f, "solid test\n");
  for (size_t t = 0; t < m.triangles.size(); ++t) {
    std::fprintf(f, "  facet normal 0 0 0\n    outer loop\n");
    for (int k = 0; k < 3; ++k) {
      const Vec3d p = m.corner(t, k);
      if (nanAt && t == 0 && k == 0) {
        std::fprintf(f, "      vertex %s %.9g %.9g\n", nanAt, p.y(), p.z());
      } else {
        std::fprintf(f, "      vertex %.9g %.9g %.9g\n", static_cast<double>(float(p.x())),
                     static_cast<double>(float(p.y())), static_cast<double>(float(p.z())));
      }
    }
    std::fprintf(f, "    endloop\n  endfacet\n");
  }
  std::fprintf(f, "endsolid test\n");
  std::fclose(f);
}

// Binary STL with the given 80-byte header text; `dropBytes` cuts the file short.
inline void writeBinaryStl(const Mesh& m, const std::string& path, const std::string& header,
                           size_t dropBytes = 0) {
  std::string bytes(80, '\0');
  std::memcpy(bytes.data(), header.data(), std::min<size_t>(80, header.size()));
  const uint32_t n = static_cast<uint32_t>(m.triangles.size());
  bytes.append(reinterpret_cast<const char*>(&n), 4);
  for (size_t t = 0; t < m.triangles.size(); ++t) {
    float rec[12] = {};
    for (int k = 0; k < 3; ++k) {
      for (int c = 0; c < 3; ++c) rec[3 + 3 * k + c] = static_cast<float>(m.corner(t, k)[c]);
    }
    bytes.append(reinterpret_cast<const char*>(rec), 48);
    bytes.append(2, '\0');
  }
  bytes.resize(bytes.size() - std::min(dropBytes, bytes.size()));
  std::ofstream(path, std::ios::binary)
      .write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// A fresh directory under the system temp dir, removed at scope exit.
using ::voxcam::tests::TempDir;

}  // namespace voxcam::testing
