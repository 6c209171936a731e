#include "planner/steep_shallow.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <unordered_map>

#include "core/errors.h"
#include "core/memory.h"

namespace voxcam::planner {

namespace {

// A drop below this found no part under the cutter (kNoMaterial).
constexpr float kOffPart = 0.5f * detail::kNoMaterial;

struct Seg {
  uint64_t from, to;  // crossing edges, rising → falling (higher side on the right)
};

// Cells within `g` cells (Chebyshev) of a set cell: two separable passes.
std::vector<uint8_t> dilate(const std::vector<uint8_t>& m, int nx, int ny, int g) {
  if (g <= 0) return m;
  std::vector<uint8_t> t(m.size(), 0), out(m.size(), 0);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      if (!m[size_t(i) + size_t(nx) * j]) continue;
      for (int k = std::max(0, i - g); k <= std::min(nx - 1, i + g); ++k) t[size_t(k) + size_t(nx) * j] = 1;
    }
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      if (!t[size_t(i) + size_t(nx) * j]) continue;
      for (int k = std::max(0, j - g); k <= std::min(ny - 1, j + g); ++k) out[size_t(i) + size_t(nx) * k] = 1;
    }
  return out;
}

}  // namespace

FinishStrategy parseFinishStrategy(const std::string& s, const std::string& where) {
  if (s == "raster") return FinishStrategy::Raster;
  if (s == "steep_and_shallow") return FinishStrategy::SteepAndShallow;
  throw UsageError("unknown finishing strategy '" + s + "' (expected raster or steep_and_shallow)",
                   where);
}

std::vector<std::vector<Vec3d>> contourPasses(const DropMap& fine, int stride,
                                              const std::vector<uint8_t>& mask, double floorZ,
                                              double dz, double pointStep, Milling milling,
                                              size_t* levelsOut, const MeshDrop* mesh,
                                              Backend backend, ContourTimes* times) {
  if (!(dz > 0)) throw InputError("contour step must be positive", "contour_step");
  if (!(pointStep > 0) || stride < 1) throw InputError("contour point step must be positive", "planner");
  const HeightMap& L = fine.layout();
  const int sub = fine.kernel().sub;
  if (mask.size() != size_t(L.nx) * size_t(L.ny))
    throw InternalError("contour mask does not match the height map");
  ContourTimes tm;
  auto tStep = std::chrono::steady_clock::now();
  auto lapTo = [&](double& acc) {
    const auto now = std::chrono::steady_clock::now();
    acc += std::chrono::duration<double>(now - tStep).count();
    tStep = now;
  };
  // Every exact drop goes through MeshDrop::dropMany in batches (the field, then each bisection
  // round of every level's points at once): the same bits as one dropZ per point, on `backend`.
  const auto dropBatch = [&](const double* xy, const double* atLeast, size_t n, double* z) {
    const auto t0 = std::chrono::steady_clock::now();
    mesh->dropMany(xy, atLeast, n, z, backend);
    tm.meshS += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++tm.dropCalls;
  };
  const auto belowBatch = [&](const double* xy, const double* level, size_t n, uint8_t* below) {
    const auto t0 = std::chrono::steady_clock::now();
    mesh->belowMany(xy, level, n, below, backend);
    tm.meshS += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++tm.dropCalls;
  };
  // The F grid: every `stride` fine lattice points over the map's lattice extent.
  const long long fineW = (long long)sub * (L.nx - 1) + 1, fineH = (long long)sub * (L.ny - 1) + 1;
  const long long W = (fineW - 1) / stride + 1, H = (fineH - 1) / stride + 1;
  checkMemory(size_t(W * H) * sizeof(float), "the contour CL field",
              "use a larger stepover or contour lattice");
  const float kNaN = std::numeric_limits<float>::quiet_NaN();
  std::vector<float> F(size_t(W * H), kNaN);
  auto cellOf = [&](long long a, long long b) {  // nearest map cell of fine lattice point (a, b)
    const long long i = std::clamp<long long>((2 * a + sub) / (2 * sub), 0, L.nx - 1);
    const long long j = std::clamp<long long>((2 * b + sub) / (2 * sub), 0, L.ny - 1);
    return mask[size_t(i) + size_t(L.nx) * size_t(j)] != 0;
  };
  // With the mesh, the points of the field that take the exact drop are marked here, counted
  // per row and dropped as one batch.
  std::vector<uint8_t> onMesh(mesh ? size_t(W * H) : 0, 0);
  std::vector<size_t> rowFirst(mesh ? size_t(H) + 1 : 0, 0);
  parallelFor(
      H,
      [&](int64_t v) {
        size_t count = 0;
        for (long long u = 0; u < W; ++u) {
          const long long a = u * stride, b = v * stride;
          if (!cellOf(a, b)) continue;
          const float d = fine.dropAt(a, b);
          if (d <= kOffPart) continue;  // the cutter is off the part: the raster's edge
          if (mesh) {
            onMesh[size_t(v * W + u)] = 1;
            ++count;
          } else {
            F[size_t(v * W + u)] = std::max(d, float(floorZ));
          }
        }
        if (mesh) rowFirst[size_t(v) + 1] = count;
      },
      4);
  if (mesh) {
    for (long long v = 0; v < H; ++v) rowFirst[size_t(v) + 1] += rowFirst[size_t(v)];
    const size_t n = rowFirst[size_t(H)];
    std::vector<double> xy(2 * n), lo(n, floorZ), z(n);
    const auto forMarked = [&](auto&& f) {  // f(field index, batch index) in row order
      parallelFor(
          H,
          [&](int64_t v) {
            size_t q = rowFirst[size_t(v)];
            for (long long u = 0; u < W; ++u)
              if (onMesh[size_t(v * W + u)]) f(v, u, q++);
          },
          4);
    };
    forMarked([&](long long v, long long u, size_t q) {
      const Vec2d p = fine.positionOf(u * stride, v * stride);
      xy[2 * q] = p.x(), xy[2 * q + 1] = p.y();
    });
    dropBatch(xy.data(), lo.data(), n, z.data());
    forMarked([&](long long v, long long u, size_t q) {
      F[size_t(v * W + u)] = float(std::max(z[q], floorZ));
    });
  }
  lapTo(tm.fieldS);
  float lo = kInf, hi = -kInf;
  for (float f : F)
    if (!std::isnan(f)) lo = std::min(lo, f), hi = std::max(hi, f);
  std::vector<std::vector<Vec3d>> out;
  if (!(hi > lo)) {
    if (levelsOut) *levelsOut = 0;
    if (times) *times = tm;
    return out;
  }
  const long long kMin = std::max(1LL, (long long)std::floor((lo - floorZ) / dz) + 1);
  const long long kMax = (long long)std::floor((hi - floorZ) / dz);
  const size_t nLevels = size_t(std::max(0LL, kMax - kMin + 1));
  if (levelsOut) *levelsOut = nLevels;
  if (nLevels == 0) {
    if (times) *times = tm;
    return out;
  }
  auto level = [&](long long k) { return floorZ + double(k) * dz; };

  // Marching squares. Corners c0..c3 counter-clockwise from (u, v); edge e_k runs c_k → c_k+1.
  // Global edge ids: horizontal (u, v)→(u+1, v) is 2·(v·W + u), vertical (u, v)→(u, v+1) + 1.
  // Bands of rows on threads, each level's segments then joined band by band: the order of a
  // serial sweep (row by row), which the chains below are walked in.
  const long long cellRows = H - 1;
  const long long nBands = std::max(1LL, std::min(cellRows, 4LL * cpuThreads()));
  auto bandSegs = std::vector<std::vector<std::vector<Seg>>>(size_t(nBands));
  parallelFor(
      nBands,
      [&](int64_t band) {
        std::vector<std::vector<Seg>>& segsB = bandSegs[size_t(band)];
        segsB.resize(nLevels);
        const long long v0 = cellRows * band / nBands, v1 = cellRows * (band + 1) / nBands;
        for (long long v = v0; v < v1; ++v)
          for (long long u = 0; u + 1 < W; ++u) {
            const float c[4] = {F[size_t(v * W + u)], F[size_t(v * W + u + 1)],
                                F[size_t((v + 1) * W + u + 1)], F[size_t((v + 1) * W + u)]};
            if (std::isnan(c[0]) || std::isnan(c[1]) || std::isnan(c[2]) || std::isnan(c[3]))
              continue;
            const float cl = std::min({c[0], c[1], c[2], c[3]});
            const float ch = std::max({c[0], c[1], c[2], c[3]});
            const uint64_t e[4] = {2 * uint64_t(v * W + u), 2 * uint64_t(v * W + u + 1) + 1,
                                   2 * uint64_t((v + 1) * W + u), 2 * uint64_t(v * W + u) + 1};
            const long long k0 = std::max(kMin, (long long)std::floor((cl - floorZ) / dz) + 1);
            const long long k1 = std::min(kMax, (long long)std::floor((ch - floorZ) / dz));
            for (long long k = k0; k <= k1; ++k) {
              const double z = level(k);
              bool up[4];
              for (int q = 0; q < 4; ++q) up[q] = c[q] >= z;
              const bool centreUp = 0.25 * (double(c[0]) + c[1] + c[2] + c[3]) >= z;
              int rising[2], falling[2], nr = 0, nf = 0;
              for (int q = 0; q < 4; ++q) {
                if (!up[q] && up[(q + 1) % 4]) rising[nr++] = q;
                if (up[q] && !up[(q + 1) % 4]) falling[nf++] = q;
              }
              auto& out2 = segsB[size_t(k - kMin)];
              if (nr == 1) {
                out2.push_back({e[rising[0]], e[falling[0]]});
              } else if (nr == 2) {  // saddle: the centre decides which corners connect
                for (int r = 0; r < 2; ++r) {
                  const int q = rising[r];
                  out2.push_back({e[q], e[centreUp ? (q + 3) % 4 : (q + 1) % 4]});
                }
              }
            }
          }
      },
      2);
  std::vector<std::vector<Seg>> segs(nLevels);
  parallelFor(
      int64_t(nLevels),
      [&](int64_t li) {
        size_t total = 0;
        for (const auto& b : bandSegs) total += b[size_t(li)].size();
        segs[size_t(li)].reserve(total);
        for (auto& b : bandSegs) {
          auto& s = b[size_t(li)];
          segs[size_t(li)].insert(segs[size_t(li)].end(), s.begin(), s.end());
          std::vector<Seg>().swap(s);
        }
      },
      4);
  bandSegs.clear();
  lapTo(tm.segmentsS);

  // The CL point of a crossing edge at level z: the last fine lattice point on the low side
  // (map), or the low end of a bisection bracket 1/4096 of the edge long (mesh): the tool at z
  // there is clear of the part, and touches it within that bracket.
  // Where the crossing is by linear interpolation of F (for thinning before the exact point).
  auto approxOn = [&](uint64_t edge, double z) {
    const long long idx = (long long)(edge / 2);
    const long long u = idx % W, v = idx / W;
    const size_t other = edge % 2 == 0 ? size_t(idx + 1) : size_t(idx + W);
    const double f0 = F[size_t(idx)], f1 = F[other];
    const double t = std::clamp((z - f0) / (f1 - f0), 0.0, 1.0);
    const Vec2d pa = fine.positionOf(u * stride, v * stride);
    const Vec2d pb = edge % 2 == 0 ? fine.positionOf((u + 1) * stride, v * stride)
                                   : fine.positionOf(u * stride, (v + 1) * stride);
    const Vec2d p = pa + t * (pb - pa);
    return Vec3d(p.x(), p.y(), z);
  };
  auto pointOnMap = [&](uint64_t edge, double z) {
    const long long idx = (long long)(edge / 2);
    const long long u = idx % W, v = idx / W;
    long long a0 = u * stride, b0 = v * stride, da = 0, db = 0;
    if (edge % 2 == 0) da = 1; else db = 1;
    // F at the ends (grid points), low → high along the edge.
    const float f0 = F[size_t(idx)];
    long long tLo = 0, tHi = stride;  // fine steps from the edge's low end
    const bool lowFirst = f0 < z;
    auto at = [&](long long t) {
      const long long s = lowFirst ? t : stride - t;
      return std::pair<long long, long long>{a0 + s * da, b0 + s * db};
    };
    while (tHi - tLo > 1) {
      const long long mid = (tLo + tHi) / 2;
      const auto [a, b] = at(mid);
      if (std::max(double(fine.dropAt(a, b)), floorZ) < z) tLo = mid; else tHi = mid;
    }
    const auto [a, b] = at(tLo);
    const Vec2d p = fine.positionOf(a, b);
    return Vec3d(p.x(), p.y(), z);
  };

  // Each level's chains, levels on threads: walked from the segments, thinned to the point step.
  struct Chain {
    std::vector<Vec3d> pts;
    std::vector<uint64_t> edges;  // the crossing edge of each point
    bool closed = false;
  };
  std::vector<std::vector<Chain>> levelChains(nLevels);
  parallelFor(
      int64_t(nLevels),
      [&](int64_t li) {
        const double z = level(li + kMin);
        const std::vector<Seg>& S = segs[size_t(li)];
        if (S.empty()) return;
        std::unordered_map<uint64_t, size_t> byFrom;
        byFrom.reserve(S.size() * 2);
        std::unordered_map<uint64_t, uint8_t> isTo;
        isTo.reserve(S.size() * 2);
        for (size_t n = 0; n < S.size(); ++n) {
          byFrom.emplace(S[n].from, n);
          isTo.emplace(S[n].to, 1);
        }
        std::vector<uint8_t> used(S.size(), 0);
        std::vector<Chain>& chains = levelChains[size_t(li)];
        // With the mesh, the chain first takes each crossing by interpolation (cheap) and only
        // the points kept by the thinning are bisected on the mesh.
        auto at = [&](uint64_t edge) { return mesh ? approxOn(edge, z) : pointOnMap(edge, z); };
        auto walk = [&](size_t n0, bool closed) {
          Chain ch;
          ch.closed = closed;
          ch.pts.push_back(at(S[n0].from));
          ch.edges.push_back(S[n0].from);
          size_t n = n0;
          while (true) {
            used[n] = 1;
            ch.pts.push_back(at(S[n].to));
            ch.edges.push_back(S[n].to);
            const auto it = byFrom.find(S[n].to);
            if (it == byFrom.end() || used[it->second]) break;
            n = it->second;
          }
          // Consecutive duplicates (lattice snapping) go, with their edges.
          size_t w = 0;
          for (size_t q = 0; q < ch.pts.size(); ++q)
            if (w == 0 || (ch.pts[q] - ch.pts[w - 1]).squaredNorm() > 1e-18) {
              ch.pts[w] = ch.pts[q];
              ch.edges[w] = ch.edges[q];
              ++w;
            }
          ch.pts.resize(w);
          ch.edges.resize(w);
          if (closed && ch.pts.size() > 1 &&
              (ch.pts.front() - ch.pts.back()).squaredNorm() < 1e-18) {
            ch.pts.pop_back();
            ch.edges.pop_back();
          }
          if (ch.pts.size() >= 2) chains.push_back(std::move(ch));
        };
        for (size_t n = 0; n < S.size(); ++n)
          if (!used[n] && !isTo.count(S[n].from)) walk(n, false);
        for (size_t n = 0; n < S.size(); ++n)
          if (!used[n]) walk(n, true);
        // Thin the chains to the point step (the grid gives a point every F-grid cell); with the
        // mesh the kept points keep their edges for the exact placement below.
        for (Chain& ch : chains) {
          std::vector<Vec3d> t;
          std::vector<uint64_t> te;
          t.push_back(ch.pts.front());
          te.push_back(ch.edges.front());
          for (size_t q = 1; q + 1 < ch.pts.size(); ++q)
            if ((ch.pts[q + 1] - t.back()).norm() > pointStep) {
              t.push_back(ch.pts[q]);
              te.push_back(ch.edges[q]);
            }
          t.push_back(ch.pts.back());
          te.push_back(ch.edges.back());
          ch.pts.swap(t);
          ch.edges.swap(te);
          if (!mesh) ch.edges.clear();
        }
      },
      1);
  std::vector<std::vector<Seg>>().swap(segs);
  lapTo(tm.chainsS);

  // The kept points exactly on the mesh: every point of every level bisected together, 12
  // rounds of one batch each (a drop depends only on its point and bound, so each point gets
  // the bracket the serial bisection gave it).
  if (mesh) {
    std::vector<size_t> first(nLevels + 1, 0);  // per level: its first point in the batch
    for (size_t li = 0; li < nLevels; ++li) {
      size_t c = 0;
      for (const Chain& ch : levelChains[li]) c += ch.pts.size();
      first[li + 1] = first[li] + c;
    }
    const size_t n = first[nLevels];
    // The bisection asks only whether the drop at a midpoint is below the level (max(drop,
    // floorZ) < z: below z where z > floorZ, never where not): MeshDrop::belowMany.
    std::vector<double> below(2 * n), above(2 * n), zq(n), xy(2 * n);
    std::vector<uint8_t> isBelow(n);
    const auto forLevelPoints = [&](auto&& f) {  // f(chain, point index, batch index, level z)
      parallelFor(
          int64_t(nLevels),
          [&](int64_t li) {
            size_t g = first[size_t(li)];
            const double z = level(li + kMin);
            for (Chain& ch : levelChains[size_t(li)])
              for (size_t q = 0; q < ch.pts.size(); ++q) f(ch, q, g++, z);
          },
          1);
    };
    forLevelPoints([&](Chain& ch, size_t q, size_t g, double z) {
      const uint64_t edge = ch.edges[q];
      const long long idx = (long long)(edge / 2);
      const long long u = idx % W, v = idx / W;
      const long long a0 = u * stride, b0 = v * stride;
      Vec2d pa = fine.positionOf(a0, b0);
      Vec2d pb =
          edge % 2 == 0 ? fine.positionOf(a0 + stride, b0) : fine.positionOf(a0, b0 + stride);
      if (!(double(F[size_t(idx)]) < z))
        std::swap(pa, pb);  // drop below z at pa, at or above at pb
      below[2 * g] = pa.x(), below[2 * g + 1] = pa.y();
      above[2 * g] = pb.x(), above[2 * g + 1] = pb.y();
      zq[g] = z > floorZ ? z : -kInf;
    });
    const int64_t nBlocks = int64_t((n + 4095) / 4096);
    for (int it = 0; it < 12; ++it) {
      parallelFor(
          nBlocks,
          [&](int64_t b) {
            for (size_t k = size_t(b) * 4096, k1 = std::min(n, k + 4096); k < k1; ++k) {
              xy[2 * k] = 0.5 * (below[2 * k] + above[2 * k]);
              xy[2 * k + 1] = 0.5 * (below[2 * k + 1] + above[2 * k + 1]);
            }
          },
          4);
      belowBatch(xy.data(), zq.data(), n, isBelow.data());
      parallelFor(
          nBlocks,
          [&](int64_t b) {
            for (size_t k = size_t(b) * 4096, k1 = std::min(n, k + 4096); k < k1; ++k) {
              double* side = isBelow[k] ? &below[2 * k] : &above[2 * k];
              side[0] = xy[2 * k], side[1] = xy[2 * k + 1];
            }
          },
          4);
    }
    forLevelPoints([&](Chain& ch, size_t q, size_t g, double z) {
      ch.pts[q] = Vec3d(below[2 * g], below[2 * g + 1], z);
    });
  }
  lapTo(tm.placeS);

  // Nearest-neighbour order from the last position, level by level top-down; closed loops start
  // at their nearest point, open ones (zigzag) at their nearer end: the next level is then a
  // short stay-down away.
  Vec2d cur(L.origin.x(), L.origin.y());
  for (size_t li = nLevels; li-- > 0;) {
    std::vector<Chain>& chains = levelChains[li];
    if (chains.empty()) continue;
    for (Chain& ch : chains) {
      ch.edges.clear();
      if (milling == Milling::Conventional) std::reverse(ch.pts.begin(), ch.pts.end());
    }
    std::vector<uint8_t> done(chains.size(), 0);
    for (size_t c = 0; c < chains.size(); ++c) {
      size_t best = 0, bestAt = 0;
      bool bestReversed = false;
      double bestD = kInf;
      for (size_t q = 0; q < chains.size(); ++q) {
        if (done[q]) continue;
        const auto& P = chains[q].pts;
        const size_t n = chains[q].closed ? P.size() : 1;
        for (size_t r = 0; r < n; ++r) {
          const double d = (P[r].head<2>() - cur).squaredNorm();
          if (d < bestD) bestD = d, best = q, bestAt = r, bestReversed = false;
        }
        if (!chains[q].closed && milling == Milling::Zigzag) {
          const double d = (P.back().head<2>() - cur).squaredNorm();
          if (d < bestD) bestD = d, best = q, bestAt = 0, bestReversed = true;
        }
      }
      done[best] = 1;
      std::vector<Vec3d> P = std::move(chains[best].pts);
      if (bestReversed) std::reverse(P.begin(), P.end());
      if (chains[best].closed) {
        std::rotate(P.begin(), P.begin() + long(bestAt), P.end());
        P.push_back(P.front());
      }
      if (P.size() < 2) continue;
      cur = P.back().head<2>();
      out.push_back(std::move(P));
    }
  }
  lapTo(tm.orderS);
  if (times) *times = tm;
  return out;
}

std::vector<std::vector<Vec3d>> steepAndShallowPasses(const HeightMap& partSafe,
                                                      const Cutter& cutter, const DropMap& part,
                                                      const DropMap* stock, const Region& region,
                                                      double floorZ,
                                                      const SteepShallowOptions& o,
                                                      Backend backend, SteepShallowStats* stats,
                                                      const MeshDrop* mesh) {
  if (!(o.steepAngleDeg > 0 && o.steepAngleDeg < 90))
    throw InputError("steep angle must be between 0 and 90 degrees, got " +
                         std::to_string(o.steepAngleDeg), "steep_angle");
  if (o.contourStep < 0) throw InputError("contour step must be positive", "contour_step");
  if (o.contourLattice < 0) throw InputError("contour lattice must be positive", "contour_lattice");
  if (std::isfinite(o.raster.maxDepth))
    throw InputError("a finishing depth-of-cut limit is not supported by the steep_and_shallow "
                     "strategy", "strategy");
  if (!(o.raster.interval > 0)) throw InputError("stepover must be positive", "--stepover");
  const HeightMap& L = part.layout();
  const int nx = L.nx, ny = L.ny, sub = part.kernel().sub;
  const double s = L.spacing;
  SteepShallowStats st;

  // 1. The CL field on the map cells and its slope.
  std::vector<float> F(size_t(nx) * ny);
  std::vector<uint8_t> off(F.size(), 0);
  parallelFor(
      ny,
      [&](int64_t j) {
        for (int i = 0; i < nx; ++i) {
          const float d = part.dropAt((long long)sub * i, (long long)sub * j);
          off[size_t(i) + size_t(nx) * j] = d <= kOffPart;
          F[size_t(i) + size_t(nx) * j] = std::max(d, float(floorZ));
        }
      },
      4);
  // Near the silhouette's edge the cutter rolls off the part onto the floor: the raster's
  // staircase handles that, contours would stack on the drop.
  const std::vector<uint8_t> nearEdge =
      dilate(off, nx, ny, int(std::ceil((cutter.radius() + s) / s)));
  const double tanSteep = std::tan(degToRad(o.steepAngleDeg));
  std::vector<uint8_t> steep(F.size(), 0);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const size_t k = size_t(i) + size_t(nx) * j;
      if (!region.inside[k] || nearEdge[k]) continue;
      auto f = [&](int ii, int jj) { return double(F[size_t(ii) + size_t(nx) * jj]); };
      const int i0 = std::max(0, i - 1), i1 = std::min(nx - 1, i + 1);
      const int j0 = std::max(0, j - 1), j1 = std::min(ny - 1, j + 1);
      const double gx = i1 > i0 ? (f(i1, j) - f(i0, j)) / ((i1 - i0) * s) : 0;
      const double gy = j1 > j0 ? (f(i, j1) - f(i, j0)) / ((j1 - j0) * s) : 0;
      steep[k] = std::hypot(gx, gy) > tanSteep;
    }
  for (size_t k = 0; k < steep.size(); ++k) {
    if (!region.inside[k]) continue;
    if (steep[k]) ++st.steepCells; else ++st.shallowCells;
  }

  // 2. The raster on the shallow cells, grown into the steep ones by a stepover and a cell: the
  // overlap CAM systems give the two strategies. Without it the floor at the foot of a wall
  // keeps a strip: the CL field turns steep where the ball's side meets the wall, the lowest
  // contour runs a contour step above the floor, and the raster stopped a cell short of where the
  // ball still reaches the floor (0.1 mm left in the compound part's floor-to-cylinder corners).
  std::vector<uint8_t> flat(steep.size(), 0);
  for (size_t k = 0; k < steep.size(); ++k) flat[k] = region.inside[k] && !steep[k];
  const std::vector<uint8_t> rasterCells =
      dilate(flat, nx, ny, int(std::ceil(o.raster.interval / s)) + 1);
  Region shallow = region;
  for (size_t k = 0; k < steep.size(); ++k) shallow.inside[k] = region.inside[k] && rasterCells[k];
  const auto tRaster = std::chrono::steady_clock::now();
  std::vector<std::vector<Vec3d>> out = finishingPasses(part, stock, shallow, floorZ, o.raster, backend);
  // With the mesh, the raster's points take the exact drop too: next to a steep wall the map's
  // drop holds the ball off the floor (the wall guard lifts the cells beside it), which left
  // 0.1 mm in the compound part's floor-to-cylinder corners where the ball does fit. One batch
  // (MeshDrop::dropMany) of every pass's points.
  if (mesh) {
    std::vector<size_t> first(out.size() + 1, 0);
    for (size_t k = 0; k < out.size(); ++k) first[k + 1] = first[k] + out[k].size();
    const size_t n = first.back();
    std::vector<double> xy(2 * n), lo(n, floorZ), z(n);
    parallelFor(
        int64_t(out.size()),
        [&](int64_t k) {
          size_t q = first[size_t(k)];
          for (const Vec3d& p : out[size_t(k)]) xy[2 * q] = p.x(), xy[2 * q + 1] = p.y(), ++q;
        },
        16);
    mesh->dropMany(xy.data(), lo.data(), n, z.data(), backend);
    parallelFor(
        int64_t(out.size()),
        [&](int64_t k) {
          size_t q = first[size_t(k)];
          for (Vec3d& p : out[size_t(k)]) p.z() = std::max(z[q++], floorZ);
        },
        16);
  }
  const auto tContour = std::chrono::steady_clock::now();
  st.rasterS = std::chrono::duration<double>(tContour - tRaster).count();

  // 3. Contours over the steep cells grown by one cell (overlap with the raster).
  if (st.steepCells > 0) {
    std::vector<uint8_t> mask = dilate(steep, nx, ny, 1);
    for (size_t k = 0; k < mask.size(); ++k) mask[k] = mask[k] && region.inside[k] && !nearEdge[k];
    const double lattice0 = s / sub;
    const double want = o.contourLattice > 0 ? o.contourLattice : o.raster.interval / 6;
    const int q = std::max(1, int(std::ceil(lattice0 / want - 1e-9)));
    constexpr int kBisect = 8;  // fine lattice steps per F-grid step: the low-side search
    const int subFine = std::min(sub * q * kBisect, 128);
    const int stride = std::max(1, subFine / (sub * q));
    const DropKernel fineKernel = makeDropKernel(cutter, s, subFine);
    const DropMap fine(partSafe, fineKernel);
    const double dz = o.contourStep > 0 ? o.contourStep
                                        : o.raster.interval * std::sin(degToRad(o.steepAngleDeg));
    const double step = o.raster.pointStep > 0 ? o.raster.pointStep : 0.5 * s;
    size_t levels = 0;
    auto contours = contourPasses(fine, stride, mask, floorZ, dz, step, o.raster.milling, &levels,
                                  mesh, backend, &st.contour);
    st.contourLevels = levels;
    st.contourPasses = contours.size();
    st.contourStep = dz;
    st.contourLattice = fine.latticeStep() * stride;
    for (auto& c : contours) {
      st.contourPoints += c.size();
      out.push_back(std::move(c));
    }
  }
  st.contourS = std::chrono::duration<double>(std::chrono::steady_clock::now() - tContour).count();
  if (stats) *stats = st;
  return out;
}

}  // namespace voxcam::planner
