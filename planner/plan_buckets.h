#pragma once
// Plan-view bucket lists of a mesh's triangles, shared by MeshDrop (mesh_drop.cpp) and the mesh
// re-cast of the part height map (machining_plane.cpp): the triangles kept from the mesh in mesh
// order, then each bucket's list of the triangles whose xy box reaches it, highest first.
//
// Built on all threads: on the 1M-triangle benchmark part the serial loops took 0.19 s for
// MeshDrop and most of the re-cast's 0.35 s on 2 cores, and both run in every plan. The lists are
// filled in any order (atomic cursors) and then sorted by (top descending, index ascending), so
// they are the same whatever the thread count.
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/memory.h"
#include "core/parallel.h"

namespace voxcam::planner::detail {

// The triangles make(f, t, edge) keeps (returns true; edge: its xy box's width + height), in mesh
// order, and the sum of their edges (summed per fixed block of the mesh, then in block order).
// Two passes over the mesh (count, then write at each block's offset: make is a few flops, a
// copy of 128 MB of triangles is not), into unconstructed storage written on all threads.
template <typename T>
using TriangleArray = std::vector<T, NoInitAllocator<T>>;

template <typename T, typename Make>
TriangleArray<T> keptTriangles(size_t n, Make&& make, double& edgeSum) {
  constexpr size_t kBlock = 4096;
  const size_t nBlocks = (n + kBlock - 1) / kBlock;
  std::vector<size_t> kept(nBlocks + 1, 0);
  std::vector<double> edge(nBlocks, 0.0);
  parallelFor(
      int64_t(nBlocks),
      [&](int64_t b) {
        size_t k = 0;
        double e = 0;
        T t;
        for (size_t f = size_t(b) * kBlock, f1 = std::min(n, f + kBlock); f < f1; ++f) {
          double ef = 0;
          if (make(f, t, ef)) {
            ++k;
            e += ef;
          }
        }
        kept[size_t(b) + 1] = k;
        edge[size_t(b)] = e;
      },
      2);
  edgeSum = 0;
  for (size_t b = 0; b < nBlocks; ++b) {
    kept[b + 1] += kept[b];
    edgeSum += edge[b];
  }
  TriangleArray<T> out(kept[nBlocks]);
  parallelFor(
      int64_t(nBlocks),
      [&](int64_t b) {
        size_t w = kept[size_t(b)];
        T t;
        double ef = 0;
        for (size_t f = size_t(b) * kBlock, f1 = std::min(n, f + kBlock); f < f1; ++f)
          if (make(f, t, ef)) out[w++] = t;
      },
      2);
  return out;
}

// CSR lists over nb buckets: start (nb + 1 offsets) and items (triangle indices). forBuckets(i, g)
// calls g(bucket) for every bucket of triangle i; top(i) is its highest z.
template <typename ForBuckets, typename Top>
void buildBucketLists(size_t nTris, size_t nb, ForBuckets&& forBuckets, Top&& top,
                      std::vector<int>& start, std::vector<int>& items) {
  std::vector<std::atomic<int>> count(nb + 1);  // value-initialised: 0
  parallelFor(
      int64_t(nTris),
      [&](int64_t i) {
        forBuckets(size_t(i),
                   [&](size_t b) { count[b + 1].fetch_add(1, std::memory_order_relaxed); });
      },
      4096);
  start.assign(nb + 1, 0);
  for (size_t b = 0; b < nb; ++b)
    start[b + 1] = start[b] + count[b + 1].load(std::memory_order_relaxed);
  items.resize(size_t(start[nb]));
  std::vector<std::atomic<int>>& cursor = count;  // reused: cursor[b] starts at start[b]
  for (size_t b = 0; b < nb; ++b) cursor[b].store(start[b], std::memory_order_relaxed);
  parallelFor(
      int64_t(nTris),
      [&](int64_t i) {
        forBuckets(size_t(i), [&](size_t b) {
          items[size_t(cursor[b].fetch_add(1, std::memory_order_relaxed))] = int(i);
        });
      },
      4096);
  // Highest first (a query stops at the first triangle it clears); ties by index.
  parallelFor(
      int64_t(nb),
      [&](int64_t b) {
        std::sort(items.begin() + start[size_t(b)], items.begin() + start[size_t(b) + 1],
                  [&](int p, int q) {
                    const double tp = top(size_t(p)), tq = top(size_t(q));
                    return tp > tq || (tp == tq && p < q);
                  });
      },
      4096);
}

}  // namespace voxcam::planner::detail
