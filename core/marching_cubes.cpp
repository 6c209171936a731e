#include "core/marching_cubes.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

namespace voxcam {

namespace {

struct CaseTable {
  // Per inside-mask: triangles as edge triples, up to 5 triangles (15 entries), -1 terminated.
  std::array<std::array<int8_t, 16>, 256> tris;
  std::array<std::array<int, 2>, 12> edgeCorners;
  std::array<int, 12> edgeAxis;

  CaseTable() {
    int e = 0;
    int edgeOf[8][8];
    for (int c = 0; c < 8; ++c)
      for (int a = 0; a < 3; ++a)
        if (!(c & (1 << a))) {
          edgeCorners[size_t(e)] = {c, c | (1 << a)};
          edgeAxis[size_t(e)] = a;
          edgeOf[c][c | (1 << a)] = edgeOf[c | (1 << a)][c] = e;
          ++e;
        }
    for (int mask = 0; mask < 256; ++mask) {
      int next[12];
      std::fill(next, next + 12, -1);
      auto in = [&](int c) { return (mask >> c) & 1; };
      for (int a = 0; a < 3; ++a)
        for (int s = 0; s < 2; ++s) {
          const int u = (a + 1) % 3, v = (a + 2) % 3;
          // Corners counter-clockwise about +a in (u, v); reversed when the face looks along -a.
          int ring[4];
          const int uv[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
          for (int q = 0; q < 4; ++q)
            ring[q] = (s << a) | (uv[q][0] << u) | (uv[q][1] << v);
          if (s == 0) std::reverse(ring, ring + 4);
          // Crossings in traversal order: entries (outside -> inside) and exits.
          int cross[4], isEntry[4], n = 0;
          for (int q = 0; q < 4; ++q) {
            const int c0 = ring[q], c1 = ring[(q + 1) % 4];
            if (in(c0) != in(c1)) {
              cross[n] = edgeOf[c0][c1];
              isEntry[n] = in(c1);
              ++n;
            }
          }
          for (int q = 0; q < n; ++q)
            if (isEntry[q]) next[cross[q]] = cross[(q + 1) % n];
        }
      int out = 0;
      bool used[12] = {};
      auto& t = tris[size_t(mask)];
      t.fill(-1);
      for (int start = 0; start < 12; ++start) {
        if (next[start] < 0 || used[start]) continue;
        int loop[12], len = 0;
        for (int x = start; !used[x]; x = next[x]) {
          used[x] = true;
          loop[len++] = x;
        }
        for (int q = 1; q + 1 < len; ++q) {
          t[size_t(out++)] = int8_t(loop[0]);
          t[size_t(out++)] = int8_t(loop[q]);
          t[size_t(out++)] = int8_t(loop[q + 1]);
        }
      }
    }
  }
};

const CaseTable& table() {
  static const CaseTable t;
  return t;
}

uint8_t tagAt(const SdfGridView& g, int bi, int bj, int bk) {
  if (bi < 0 || bj < 0 || bk < 0 || bi >= g.bx || bj >= g.by || bk >= g.bz) return 0;
  const uint32_t t = g.table[bi + g.bx * (bj + g.by * bk)];
  return t >= 2 ? 2 : uint8_t(t);
}

}  // namespace

Mesh marchingCubes(const SdfGridView& g, float iso) {
  const CaseTable& T = table();
  constexpr int B = kSdfBrick;
  const int nbx = g.bx + 1, nby = g.by + 1, nbz = g.bz + 1;
  const int64_t nb = int64_t(nbx) * nby * nbz;
  // Vertex key: the edge's lower corner (voxel, offset by one so -1 fits) and its axis.
  const int64_t sx = int64_t(g.nx) + 2, sy = int64_t(g.ny) + 2;
  auto key = [&](int i, int j, int k, int axis) {
    return ((int64_t(k + 1) * sy + (j + 1)) * sx + (i + 1)) * 3 + axis;
  };
  std::vector<std::vector<int64_t>> perBrick(static_cast<size_t>(nb));
#pragma omp parallel for schedule(dynamic, 16)
  for (int64_t b = 0; b < nb; ++b) {
    const int bi = int(b % nbx), bj = int((b / nbx) % nby), bk = int(b / (int64_t(nbx) * nby));
    // Cells with origin in [B·b − 1, B·b + B − 2] touch bricks b−1 and b on each axis.
    uint8_t t0 = tagAt(g, bi, bj, bk);
    bool uniform = t0 != 2;
    for (int q = 0; q < 8 && uniform; ++q)
      uniform = tagAt(g, bi - (q & 1), bj - ((q >> 1) & 1), bk - ((q >> 2) & 1)) == t0;
    if (uniform) continue;
    std::vector<int64_t>& out = perBrick[size_t(b)];
    for (int k = B * bk - 1; k <= B * bk + B - 2; ++k)
      for (int j = B * bj - 1; j <= B * bj + B - 2; ++j)
        for (int i = B * bi - 1; i <= B * bi + B - 2; ++i) {
          if (i >= g.nx || j >= g.ny || k >= g.nz) continue;
          int mask = 0;
          for (int c = 0; c < 8; ++c)
            if (float(g.get(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1))) > iso)
              mask |= 1 << c;
          if (mask == 0 || mask == 255) continue;
          const auto& tr = T.tris[size_t(mask)];
          for (int q = 0; q < 15 && tr[size_t(q)] >= 0; ++q) {
            const auto& ec = T.edgeCorners[size_t(tr[size_t(q)])];
            const int c0 = ec[0];
            out.push_back(key(i + (c0 & 1), j + ((c0 >> 1) & 1), k + ((c0 >> 2) & 1),
                              T.edgeAxis[size_t(tr[size_t(q)])]));
          }
        }
  }
  std::vector<int64_t> corners;
  size_t total = 0;
  for (const auto& v : perBrick) total += v.size();
  corners.reserve(total);
  for (auto& v : perBrick) {
    corners.insert(corners.end(), v.begin(), v.end());
    std::vector<int64_t>().swap(v);
  }
  std::vector<int64_t> keys = corners;
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  Mesh m;
  m.vertices.resize(keys.size());
#pragma omp parallel for schedule(static)
  for (int64_t n = 0; n < int64_t(keys.size()); ++n) {
    const int64_t kk = keys[size_t(n)];
    const int axis = int(kk % 3);
    int64_t rest = kk / 3;
    const int i = int(rest % sx) - 1;
    rest /= sx;
    const int j = int(rest % sy) - 1, k = int(rest / sy) - 1;
    const int di = axis == 0, dj = axis == 1, dk = axis == 2;
    const float a = g.get(i, j, k), c = g.get(i + di, j + dj, k + dk);
    const double t = c != a ? std::clamp(double(iso - a) / double(c - a), 0.0, 1.0) : 0.5;
    m.vertices[size_t(n)] =
        Vec3d(g.ox + g.voxel * (i + t * di), g.oy + g.voxel * (j + t * dj),
              g.oz + g.voxel * (k + t * dk));
  }
  m.triangles.resize(corners.size() / 3);
#pragma omp parallel for schedule(static)
  for (int64_t t = 0; t < int64_t(m.triangles.size()); ++t) {
    int idx[3];
    for (int q = 0; q < 3; ++q)
      idx[q] = int(std::lower_bound(keys.begin(), keys.end(), corners[size_t(3 * t + q)]) -
                   keys.begin());
    m.triangles[size_t(t)] = Eigen::Vector3i(idx[0], idx[1], idx[2]);
  }
  return m;
}

}  // namespace voxcam
