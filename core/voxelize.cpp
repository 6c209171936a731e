// Mesh → SdfGrid (see voxelize.h). Work is organised per brick column (8×8 voxel columns): its
// triangle list, its column crossings, then each brick of the column, so threads never share
// output and the CUDA twin can mirror the loop.
#include "core/voxelize.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <string>

#include "core/errors.h"
#include "core/memory.h"
#include "core/voxelize_setup.h"

namespace voxcam {

namespace {

constexpr int kB = kSdfBrick;
constexpr int kBV = kB * kB * kB;

vox::Setup prepare(const Mesh& mesh, const GridSpec& spec, const VoxelizeOptions& opts) {
  vox::Setup s;
  s.minBlocks = opts.cudaMinBlocks;
  s.nx = spec.dims.x();
  s.ny = spec.dims.y();
  s.nz = spec.dims.z();
  s.bx = (s.nx + kB - 1) / kB;
  s.by = (s.ny + kB - 1) / kB;
  s.bz = (s.nz + kB - 1) / kB;
  s.ox = spec.origin.x();
  s.oy = spec.origin.y();
  s.oz = spec.origin.z();
  s.voxel = spec.voxel;
  s.w = spec.rampHalfWidth();
  // Supersampled voxels see the surface within half a voxel diagonal; the narrow band within w.
  s.band = std::max(s.w, spec.voxel);
  s.sub = opts.method == VoxelizeMethod::Supersample ? opts.supersample : 1;
  if (s.sub < 1 || s.sub > 16) throw InputError("supersample must be in 1..16", "voxelize");

  const size_t nt = mesh.triangles.size();
  // Both written in full by the parallel pass below (NoInitAllocator: a serial value-initialising
  // resize first-touched these 100 MB on one thread).
  s.tris.resize(nt);
  // Per triangle: its brick-column range and brick-layer range (ci0, ci1, cj0, cj1, cz0, cz1),
  // ci1 < ci0 when it is nowhere near a voxel (then only those two are set). Parallel; the
  // binning below is a cheap serial pass in triangle order (deterministic lists).
  std::vector<int, NoInitAllocator<int>> range(nt * 6);
  parallelFor(
      int64_t(nt),
      [&](int64_t tt) {
        const size_t t = size_t(tt);
        vox::Tri& tr = s.tris[t];
        const Vec3d a = mesh.corner(t, 0), b = mesh.corner(t, 1), c = mesh.corner(t, 2);
        for (int k = 0; k < 3; ++k) {
          tr.a[k] = a[k];
          tr.b[k] = b[k];
          tr.c[k] = c[k];
        }
        double lo[3], hi[3];
        for (int k = 0; k < 3; ++k) {
          lo[k] = std::min({tr.a[k], tr.b[k], tr.c[k]}) - s.band;
          hi[k] = std::max({tr.a[k], tr.b[k], tr.c[k]}) + s.band;
        }
        int i0, i1, j0, j1, k0, k1;
        vox::voxelRange(lo[0], hi[0], s.ox, s.voxel, s.nx, i0, i1);
        vox::voxelRange(lo[1], hi[1], s.oy, s.voxel, s.ny, j0, j1);
        vox::voxelRange(lo[2], hi[2], s.oz, s.voxel, s.nz, k0, k1);
        int* r = &range[t * 6];
        if (i1 < i0 || j1 < j0 || k1 < k0) {
          r[0] = 1;
          r[1] = 0;
          return;
        }
        r[0] = i0 / kB;
        r[1] = i1 / kB;
        r[2] = j0 / kB;
        r[3] = j1 / kB;
        r[4] = k0 / kB;
        r[5] = k1 / kB;
      },
      4096);
  // CSR binning by brick column: count, prefix, fill.
  const size_t ncol = size_t(s.bx) * s.by;
  std::vector<uint32_t> count(ncol + 1, 0);
  const size_t nbricks = ncol * s.bz;
  s.alloc.assign(nbricks, 0);
  for (size_t t = 0; t < nt; ++t) {
    const int* r = &range[t * 6];
    if (r[1] < r[0]) continue;
    for (int cj = r[2]; cj <= r[3]; ++cj)
      for (int ci = r[0]; ci <= r[1]; ++ci) {
        ++count[size_t(ci) + size_t(s.bx) * cj];
        for (int cz = r[4]; cz <= r[5]; ++cz)
          s.alloc[size_t(ci) + size_t(s.bx) * (cj + size_t(s.by) * cz)] = 1;
      }
  }
  s.colStart.assign(ncol + 1, 0);
  for (size_t c = 0; c < ncol; ++c) s.colStart[c + 1] = s.colStart[c] + count[c];
  s.colTris.resize(s.colStart[ncol]);
  std::vector<uint32_t> fill(s.colStart.begin(), s.colStart.end() - 1);
  for (size_t t = 0; t < nt; ++t) {
    const int* r = &range[t * 6];
    if (r[1] < r[0]) continue;
    for (int cj = r[2]; cj <= r[3]; ++cj)
      for (int ci = r[0]; ci <= r[1]; ++ci)
        s.colTris[fill[size_t(ci) + size_t(s.bx) * cj]++] = uint32_t(t);
  }
  s.poolIndex.assign(nbricks, 0);
  size_t n = 0;
  for (size_t b = 0; b < nbricks; ++b)
    if (s.alloc[b]) s.poolIndex[b] = uint32_t(n++);
  s.allocated = n;
  return s;
}

// Crossings of the sub-columns of one brick column, sorted per sub-column (CSR).
// With each crossing its triangle (the narrow band seeds its voxels' distances with it).
struct ColumnCrossings {
  std::vector<uint32_t> start;
  std::vector<double> z;
  std::vector<uint32_t> tri;
  const double* at(int c, int& n) const {
    n = int(start[c + 1] - start[c]);
    return z.data() + start[c];
  }
};

void columnCrossings(const vox::Setup& s, int cbx, int cby, ColumnCrossings& out) {
  const int S = s.sub, side = kB * S;
  const int ncols = side * side;
  // (sub-column, z, triangle): sorted, the z of each sub-column ascend as they did without the
  // triangle (equal z are interchangeable for the parity).
  struct Hit {
    int c;
    double z;
    uint32_t t;
    bool operator<(const Hit& o) const {
      return c < o.c || (c == o.c && (z < o.z || (z == o.z && t < o.t)));
    }
  };
  std::vector<Hit> hits;
  const size_t col = size_t(cbx) + size_t(s.bx) * cby;
  const double sv = s.voxel / S;
  // Sub-column (u, v) sits at voxel centre + subOffset: world = origin + voxel·(i + off).
  const double x0 = s.ox + s.voxel * (cbx * kB + vox::subOffset(0, S));
  const double y0 = s.oy + s.voxel * (cby * kB + vox::subOffset(0, S));
  for (uint32_t q = s.colStart[col]; q < s.colStart[col + 1]; ++q) {
    const uint32_t ti = s.colTris[q];
    const vox::Tri& t = s.tris[ti];
    const double lx = std::min({t.a[0], t.b[0], t.c[0]}), hx = std::max({t.a[0], t.b[0], t.c[0]});
    const double ly = std::min({t.a[1], t.b[1], t.c[1]}), hy = std::max({t.a[1], t.b[1], t.c[1]});
    // A little slack (1e-6 mm): the exact test below decides, the range only has to be a superset
    // (a column exactly through a vertex may count for this triangle).
    int u0, u1, v0, v1;
    vox::voxelRange(lx - 1e-6, hx + 1e-6, x0, sv, side, u0, u1);
    vox::voxelRange(ly - 1e-6, hy + 1e-6, y0, sv, side, v0, v1);
    for (int v = v0; v <= v1; ++v)
      for (int u = u0; u <= u1; ++u) {
        // Same expression as the CUDA kernel, so both see identical column positions.
        const int i = cbx * kB + u / S, j = cby * kB + v / S;
        const double px = s.ox + s.voxel * (i + vox::subOffset(u % S, S));
        const double py = s.oy + s.voxel * (j + vox::subOffset(v % S, S));
        double z;
        if (vox::columnCrossing(t, px, py, &z)) hits.push_back({u + side * v, z, ti});
      }
  }
  std::sort(hits.begin(), hits.end());
  out.start.assign(ncols + 1, 0);
  out.z.resize(hits.size());
  out.tri.resize(hits.size());
  for (size_t h = 0; h < hits.size(); ++h) {
    ++out.start[hits[h].c + 1];
    out.z[h] = hits[h].z;
    out.tri[h] = hits[h].t;
  }
  for (int c = 0; c < ncols; ++c) out.start[c + 1] += out.start[c];
}

// A column triangle with what every brick of the column needs: its band-grown box and voxel
// ranges, unit normal, and bounding sphere (centroid, radius rounded up).
struct ColTri {
  const vox::Tri* t;
  double lo[3], hi[3], nrm[3], ctr[3], r;
  // Unit in-plane outward normals of the edges ab, bc, ca (edge bound in narrowBrick; edge e
  // starts at vertex e).
  double em[3][3];
  int i0, i1, j0, j1, k0, k1;
  bool planar, edges;
};

// The column's triangles, nearest (centroid to column centre, in xy) first: the early best
// distances are then small and the bounds of narrowBrick skip most exact queries.
void prepareColumnTris(const vox::Setup& s, int cbx, int cby, std::vector<ColTri>& out) {
  const size_t col = size_t(cbx) + size_t(s.bx) * cby;
  std::vector<ColTri> tmp;
  tmp.reserve(s.colStart[col + 1] - s.colStart[col]);
  out.clear();
  out.reserve(s.colStart[col + 1] - s.colStart[col]);
  for (uint32_t q = s.colStart[col]; q < s.colStart[col + 1]; ++q) {
    const vox::Tri& t = s.tris[s.colTris[q]];
    ColTri c;
    c.t = &t;
    for (int k = 0; k < 3; ++k) {
      c.lo[k] = std::min({t.a[k], t.b[k], t.c[k]}) - s.band;
      c.hi[k] = std::max({t.a[k], t.b[k], t.c[k]}) + s.band;
    }
    vox::voxelRange(c.lo[0], c.hi[0], s.ox, s.voxel, s.nx, c.i0, c.i1);
    vox::voxelRange(c.lo[1], c.hi[1], s.oy, s.voxel, s.ny, c.j0, c.j1);
    vox::voxelRange(c.lo[2], c.hi[2], s.oz, s.voxel, s.nz, c.k0, c.k1);
    if (c.j1 < c.j0 || c.k1 < c.k0) c.i1 = c.i0 - 1;  // empty: skipped by every brick
    // The distance to the triangle's plane bounds the distance to the triangle from below:
    // voxels farther than the band or than their current best skip the exact query.
    c.nrm[0] = (t.b[1] - t.a[1]) * (t.c[2] - t.a[2]) - (t.b[2] - t.a[2]) * (t.c[1] - t.a[1]);
    c.nrm[1] = (t.b[2] - t.a[2]) * (t.c[0] - t.a[0]) - (t.b[0] - t.a[0]) * (t.c[2] - t.a[2]);
    c.nrm[2] = (t.b[0] - t.a[0]) * (t.c[1] - t.a[1]) - (t.b[1] - t.a[1]) * (t.c[0] - t.a[0]);
    const double nl = std::sqrt(vox::dot3(c.nrm, c.nrm));
    c.planar = nl > 0;
    if (c.planar)
      for (double& v : c.nrm) v /= nl;
    double r2 = 0;
    for (int k = 0; k < 3; ++k) c.ctr[k] = (t.a[k] + t.b[k] + t.c[k]) / 3;
    for (const double* v : {t.a, t.b, t.c}) {
      const double dx = v[0] - c.ctr[0], dy = v[1] - c.ctr[1], dz = v[2] - c.ctr[2];
      r2 = std::max(r2, dx * dx + dy * dy + dz * dz);
    }
    c.r = std::sqrt(r2) * (1 + 1e-9) + 1e-12;
    // Edge normals n × edge, for triangles that are not slivers (|n| unrounded ≥ 1e-3 of the
    // longest edge squared: the normal and these are then good to ~1e-13 relative).
    c.edges = false;
    if (c.planar) {
      const double* v[3] = {t.a, t.b, t.c};
      double e2max = 0;
      for (int e = 0; e < 3; ++e) {
        const double* u = v[e];
        const double* w = v[(e + 1) % 3];
        const double d[3] = {w[0] - u[0], w[1] - u[1], w[2] - u[2]};
        e2max = std::max(e2max, vox::dot3(d, d));
        double* m = c.em[e];
        m[0] = d[1] * c.nrm[2] - d[2] * c.nrm[1];
        m[1] = d[2] * c.nrm[0] - d[0] * c.nrm[2];
        m[2] = d[0] * c.nrm[1] - d[1] * c.nrm[0];
        const double ml = std::sqrt(vox::dot3(m, m));
        if (ml > 0)
          for (int k = 0; k < 3; ++k) m[k] /= ml;
      }
      c.edges = nl >= 1e-3 * e2max;
    }
    tmp.push_back(c);
  }
  const double cx = s.ox + s.voxel * (cbx * kB + 0.5 * (kB - 1)),
               cy = s.oy + s.voxel * (cby * kB + 0.5 * (kB - 1));
  // Sorted by key through an index (a ColTri is ~250 bytes: moving them took the sort's time).
  std::vector<std::pair<double, uint32_t>> order(tmp.size());
  for (size_t q = 0; q < tmp.size(); ++q) {
    const ColTri& c = tmp[q];
    order[q] = {(c.ctr[0] - cx) * (c.ctr[0] - cx) + (c.ctr[1] - cy) * (c.ctr[1] - cy), uint32_t(q)};
  }
  // Ties by triangle (tmp is in colTris order, ascending triangle index = ascending address).
  std::sort(order.begin(), order.end());
  for (const auto& o : order) out.push_back(tmp[o.second]);
}

// The planar-triangle loop of narrowBrick over the voxel columns its box covers in one brick:
// each column's layer lanes tested four at a time, branch-free, into a bit mask. GCC's vector
// extension, so one source serves every CPU: an AVX clone where the CPU has AVX (chosen at load
// time), otherwise two SSE2 halves (x86-64's baseline) or scalars. AVX alone, not FMA: the same
// IEEE operations in every clone, the same values. GCC only for the clones: clang (the fuzz build)
// gets the default one.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define VOXCAM_AVX_CLONES __attribute__((target_clones("avx", "default")))
#else
#define VOXCAM_AVX_CLONES
#endif
struct PlanarTriBrick {
  int i0, i1, j0, j1, bi, bj, ka, kb;
  double ox, oy, voxel, n0, n1, n2, a0, a1, band2;
  const double (*m)[3];
  const double* const* v;
  const double* dza;
  const double (*dze)[kB];
  const double* zk;
  const vox::Tri* t;
  double* d2;
};

typedef double Lanes __attribute__((vector_size(32)));
typedef long long LaneMask __attribute__((vector_size(32)));
constexpr int kLanes = 4;

inline Lanes splat(double x) { return Lanes{x, x, x, x}; }
inline Lanes loadLanes(const double* p) {
  Lanes r;
  __builtin_memcpy(&r, p, sizeof r);  // unaligned: a column's lanes are 16-byte aligned only
  return r;
}
// max(a, b) as maxpd: b unless a > b (so b where either is NaN).
inline Lanes maxLanes(Lanes a, Lanes b) { return a > b ? a : b; }

VOXCAM_AVX_CLONES void planarTriBrick(const PlanarTriBrick& a) {
  const Lanes vn2 = splat(a.n2), vband2 = splat(a.band2), vrel = splat(1 + 1e-9),
              vabs = splat(1e-12);
  const Lanes vm0 = splat(a.m[0][2]), vm1 = splat(a.m[1][2]), vm2 = splat(a.m[2][2]);
  const uint32_t range = (2u << a.kb) - (1u << a.ka);
  for (int j = a.j0; j <= a.j1; ++j) {
    const double y = a.oy + a.voxel * j;
    for (int i = a.i0; i <= a.i1; ++i) {
      const double x = a.ox + a.voxel * i;
      double* cd2 = a.d2 + kB * ((i - a.bi) + kB * (j - a.bj));
      const Lanes vpxy = splat(a.n0 * (x - a.a0) + a.n1 * (y - a.a1));
      const Lanes vs0 = splat(a.m[0][0] * (x - a.v[0][0]) + a.m[0][1] * (y - a.v[0][1]));
      const Lanes vs1 = splat(a.m[1][0] * (x - a.v[1][0]) + a.m[1][1] * (y - a.v[1][1]));
      const Lanes vs2 = splat(a.m[2][0] * (x - a.v[2][0]) + a.m[2][1] * (y - a.v[2][1]));
      uint32_t mask = 0;
      for (int lk = a.ka & ~(kLanes - 1); lk <= a.kb; lk += kLanes) {
        const Lanes pd = vpxy + vn2 * loadLanes(a.dza + lk);
        const Lanes pd2 = pd * pd;
        Lanes o = splat(0);
        o = maxLanes(o, vs0 + vm0 * loadLanes(a.dze[0] + lk));
        o = maxLanes(o, vs1 + vm1 * loadLanes(a.dze[1] + lk));
        o = maxLanes(o, vs2 + vm2 * loadLanes(a.dze[2] + lk));
        const Lanes best = loadLanes(cd2 + lk);
        const Lanes thr = best * vrel + vabs;
        const Lanes lb = pd2 + o * o;
        const LaneMask rej = (pd2 > vband2) | (pd2 >= best) | (lb > thr);
        const LaneMask bits = ~rej & LaneMask{1, 2, 4, 8};
        mask |= uint32_t(bits[0] | bits[1] | bits[2] | bits[3]) << lk;
      }
      mask &= range;
      while (mask) {
        const int lk = __builtin_ctz(mask);
        mask &= mask - 1;
        const double p[3] = {x, y, a.zk[lk]};
        const double q = vox::pointTriangleDist2(p, *a.t);
        if (q < cd2[lk]) cd2[lk] = q;
      }
    }
  }
}

// d2 of one brick, z fastest (d2[lk + 8·(li + 8·lj)]): the least squared exact point-triangle
// distance (vox::pointTriangleDist2) over the column's triangles whose band reaches the voxel.
//
// Why the bytes are those of the plain loop (and of the CUDA kernel, which culls with the plane
// bound only, in another order): the result is the minimum over every pair within the band, and
// a pair is skipped only when a lower bound shows it cannot lower the voxel's best:
//   plane   pd² = (n·(p − a))² ≥ the band² or ≥ the best: the plain loop's test and expression
//           (same association, only hoisted: the xy part per voxel column, the z part per layer);
//   edge    pd² + max(0, m_e·(p − v_e))² > best·(1 + 1e-9) + 1e-12 mm²: the in-plane distance to
//           the triangle is at least the distance outside any edge's line (m_e the unit in-plane
//           outward edge normal), and the margin is far above the rounding (< 1e-13 mm²; slivers,
//           whose normal is less accurate, leave this bound out);
//   sphere  for degenerate triangles only, the plain loop's test.
// Seeds (below) are pairs within the band, ones the plain loop considers too. Where a bound sits
// within rounding of the best, the plain loop and the CUDA kernel can already differ by an ulp of
// d2; the byte changes only if that ulp crosses a rounding tie of encodeByte.
//
// The tests of one column's voxels are independent (each writes only its own voxel), so they are
// evaluated branch-free into a bit mask, four lanes at a time (planarTriBrick), and only the
// survivors branch: the plane test alone rejected ~60 % of the pairs in no predictable pattern, and
// its mispredictions were most of the loop's time. Scene constants are copied to locals: the stores
// to d2 could alias them.
void narrowBrick(const vox::Setup& s, const std::vector<ColTri>& ct, const ColumnCrossings& cc,
                 int cbx, int cby, int cbz, double* d2) {
  std::fill(d2, d2 + kBV, kInf);
  const double ox = s.ox, oy = s.oy, oz = s.oz, voxel = s.voxel, band = s.band;
  const double zlo = oz + voxel * (cbz * kB), zhi = zlo + voxel * (kB - 1);
  const double band2 = band * band, invVoxel = 1.0 / voxel;
  const int bi = cbx * kB, bj = cby * kB, bk = cbz * kB;
  // Seeds: a voxel within the band vertically of a crossing of its column gets its exact
  // distance to that triangle first. On most of a surface that is the nearest triangle or close
  // to it, so the bounds below then skip nearly every other exact query (the column order alone
  // left ~7 exact queries per band voxel). Only pairs within the band are taken, all of them
  // pairs the loop below would also consider, so the minimum is unchanged.
  for (int lj = 0; lj < kB; ++lj)
    for (int li = 0; li < kB; ++li) {
      int n;
      const double* zs = cc.at(li + kB * lj, n);
      const uint32_t* ts = cc.tri.data() + (zs - cc.z.data());
      const double x = ox + voxel * (bi + li), y = oy + voxel * (bj + lj);
      for (int h = 0; h < n; ++h) {
        const double zc = zs[h];
        if (zc < zlo - band || zc > zhi + band) continue;
        const int ka = std::max(0, int(std::ceil((zc - band - zlo) * invVoxel - 1e-6)));
        const int kb = std::min(kB - 1, int(std::floor((zc + band - zlo) * invVoxel + 1e-6)));
        const vox::Tri& t = s.tris[ts[h]];
        for (int lk = ka; lk <= kb; ++lk) {
          const int l = lk + kB * (li + kB * lj);
          const double p[3] = {x, y, oz + voxel * (bk + lk)};
          const double q = vox::pointTriangleDist2(p, t);
          if (q <= band2 && q < d2[l]) d2[l] = q;
        }
      }
    }
  // Per triangle and brick: the z terms of every bound for the brick's 8 layers (z − a_z for the
  // plane, (z − centre_z)² for the sphere, z − v_z for the edges), the lanes of a voxel column.
  alignas(64) double zk[kB], dza[kB], ez2[kB], dze[3][kB];
  for (int lk = 0; lk < kB; ++lk) zk[lk] = oz + voxel * (bk + lk);
  for (const ColTri& c : ct) {
    if (c.hi[2] < zlo || c.lo[2] > zhi || c.i1 < c.i0) continue;
    const vox::Tri& t = *c.t;
    const int i0 = std::max(c.i0, bi), i1 = std::min(c.i1, bi + kB - 1);
    const int j0 = std::max(c.j0, bj), j1 = std::min(c.j1, bj + kB - 1);
    const int k0 = std::max(c.k0, bk), k1 = std::min(c.k1, bk + kB - 1);
    if (i1 < i0 || j1 < j0 || k1 < k0) continue;
    const double n0 = c.nrm[0], n1 = c.nrm[1], n2 = c.nrm[2];
    const double a0 = t.a[0], a1 = t.a[1], a2 = t.a[2];
    const double c0 = c.ctr[0], c1 = c.ctr[1], c2 = c.ctr[2], r = c.r;
    const double* v[3] = {t.a, t.b, t.c};
    // A sliver's edge normals are not trusted: zero, the edge bound is then the plane bound.
    double m[3][3] = {};
    if (c.edges)
      for (int e = 0; e < 3; ++e)
        for (int k = 0; k < 3; ++k) m[e][k] = c.em[e][k];
    for (int lk = 0; lk < kB; ++lk) {
      dza[lk] = zk[lk] - a2;
      const double ez = zk[lk] - c2;
      ez2[lk] = ez * ez;
      for (int e = 0; e < 3; ++e) dze[e][lk] = zk[lk] - v[e][2];
    }
    // A voxel column's lanes are the triangle's box layers: its plane's band covers ±band/|n_z|
    // of them, but computing that per column (a floor and a ceil) cost more than the few extra
    // lanes the vector tests below reject.
    const int ka = k0 - bk, kb = k1 - bk;
    if (c.planar) {
      const PlanarTriBrick a{i0, i1, j0, j1, bi,    bj, ka, kb,  ox,  oy, voxel, n0,
                             n1, n2, a0, a1, band2, m,  v,  dza, dze, zk, &t,    d2};
      planarTriBrick(a);
      continue;
    }
    // A degenerate triangle: the bounding-sphere bound alone.
    for (int j = j0; j <= j1; ++j) {
      const double y = oy + voxel * j;
      for (int i = i0; i <= i1; ++i) {
        const double x = ox + voxel * i;
        const double ex = x - c0, ey = y - c1, e2xy = ex * ex + ey * ey;
        const int l0 = kB * ((i - bi) + kB * (j - bj));
        double* cd2 = d2 + l0;
        uint32_t mask = 0;
        for (int lk = ka; lk <= kb; ++lk) {
          const double rc = r + std::sqrt(cd2[lk]);
          mask |= uint32_t(!(e2xy + ez2[lk] > rc * rc * (1 + 1e-9))) << lk;
        }
        while (mask) {
          const int lk = __builtin_ctz(mask);
          mask &= mask - 1;
          const double p[3] = {x, y, zk[lk]};
          const double q = vox::pointTriangleDist2(p, t);
          if (q < cd2[lk]) cd2[lk] = q;
        }
      }
    }
  }
}

void brickColumn(const vox::Setup& s, int cbx, int cby, std::vector<uint32_t>& table,
                 BrickPool& pool) {
  ColumnCrossings cc;
  columnCrossings(s, cbx, cby, cc);
  const int S = s.sub, side = kB * S;
  const size_t col = size_t(cbx) + size_t(s.bx) * cby;
  std::vector<double> d2(kBV);
  std::vector<ColTri> ct;
  bool prepped = false;
  for (int cbz = 0; cbz < s.bz; ++cbz) {
    const size_t b = col + size_t(s.bx) * s.by * cbz;
    if (!s.alloc[b]) {
      int n;
      const double* zs = cc.at(0, n);
      const double z = s.oz + s.voxel * (cbz * kB + (S > 1 ? vox::subOffset(0, S) : 0.0));
      table[b] = (vox::crossingsBelow(zs, n, z) & 1) ? kSdfBrickInside : kSdfBrickOutside;
      continue;
    }
    table[b] = s.poolIndex[b] + 2;
    uint8_t* out = pool.data() + size_t(s.poolIndex[b]) * kBV;
    if (S == 1) {
      if (!prepped) {
        prepareColumnTris(s, cbx, cby, ct);
        prepped = true;
      }
      narrowBrick(s, ct, cc, cbx, cby, cbz, d2.data());
      for (int lk = 0; lk < kB; ++lk)
        for (int lj = 0; lj < kB; ++lj)
          for (int li = 0; li < kB; ++li) {
            const int l = li + kB * (lj + kB * lk);
            int n;
            const double* zs = cc.at(li + side * lj, n);
            const double z = s.oz + s.voxel * (cbz * kB + lk);
            const double d = std::min(std::sqrt(d2[lk + kB * (li + kB * lj)]), s.band);
            const bool in = vox::crossingsBelow(zs, n, z) & 1;
            out[l] = vox::encodeByte(in ? -d : d, s.w);
          }
    } else {
      const double inv = 1.0 / (double(S) * S * S);
      for (int lk = 0; lk < kB; ++lk)
        for (int lj = 0; lj < kB; ++lj)
          for (int li = 0; li < kB; ++li) {
            int inside = 0;
            for (int sy = 0; sy < S; ++sy)
              for (int sx = 0; sx < S; ++sx) {
                int n;
                const double* zs = cc.at(li * S + sx + side * (lj * S + sy), n);
                for (int sz = 0; sz < S; ++sz) {
                  const double z = s.oz + s.voxel * (cbz * kB + lk + vox::subOffset(sz, S));
                  inside += vox::crossingsBelow(zs, n, z) & 1;
                }
              }
            const double f = inside * inv;
            out[li + kB * (lj + kB * lk)] = vox::encodeByte((0.5 - f) * s.voxel, s.w);
          }
    }
  }
}

GridSpec specFor(const Mesh& mesh, const VoxelizeOptions& opts) {
  if (!(opts.voxel > 0) || !std::isfinite(opts.voxel))
    throw InputError(
        "voxel size must be a positive number of mm, got " + std::to_string(opts.voxel), "--voxel");
  const double margin =
      opts.margin >= 0 ? opts.margin : 0.5 * opts.rampVoxels * opts.voxel + 2 * opts.voxel;
  return GridSpec::covering(mesh.bounds(), opts.voxel, margin, opts.rampVoxels);
}

void throwIfOpen(const EdgeCounts& e) {
  if (e.boundary || e.nonManifold)
    throw InputError("mesh is not closed (" + std::to_string(e.boundary) + " boundary edges, " +
                         std::to_string(e.nonManifold) +
                         " non-manifold edges): voxelizing needs a watertight solid; repair it "
                         "first (voxcam mesh --repair cannot fill holes)",
                     "voxelize");
}

// checkClosed: the closed-mesh check here (the CUDA path runs it on the device instead).
void validate(const Mesh& mesh, const GridSpec& spec, bool checkClosed) {
  if (mesh.triangles.empty()) throw InputError("mesh has no triangles", "voxelize");
  if (checkClosed) throwIfOpen(countOpenEdges(mesh));
  const double area = mesh.area();
  // Bytes at voxel v on a grid over the same box: the grid, the voxelizer's own pool (bricks
  // within the band) and its triangle bins.
  const auto need = [&](const GridSpec& g) {
    const double brickEdge = kB * g.voxel;
    const double bandBricks = area / (brickEdge * brickEdge) * 3.0;
    return double(SdfGrid::estimateBytes(g, area)) + bandBricks * double(kBV) +
           double(mesh.triangles.size() * (sizeof(vox::Tri) + 32));
  };
  const double needed = need(spec);
  if (needed <= double(memoryBudget())) return;
  char what[96];
  std::snprintf(what, sizeof what, "voxelizing %zu triangles at %.4g mm", mesh.triangles.size(),
                spec.voxel);
  // Bytes fall with the voxel: bisect for the finest voxel that fits (issue 10: say what fits).
  const Aabb box = spec.bounds();
  const auto fits = [&](double v) {
    try {
      return need(GridSpec::covering(box, v, 0.0, spec.rampVoxels)) <= double(memoryBudget());
    } catch (const Error&) {
      return false;
    }
  };
  std::string hint;
  double lo = spec.voxel, hi = spec.voxel * 2;
  while (!fits(hi) && hi < 1e6) hi *= 2;
  if (fits(hi)) {
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (lo + hi);
      (fits(mid) ? hi : lo) = mid;
    }
    char h[64];
    std::snprintf(h, sizeof h, "the finest voxel that fits is %.4g mm", std::ceil(hi * 1e4) / 1e4);
    hint = h;
  }
  checkMemory(size_t(std::min(needed, 0x1p62)), what, hint);
}

}  // namespace

EdgeCounts countOpenEdges(const Mesh& mesh) {
  // Edges bucketed by their smaller vertex (CSR), then each vertex's short list sorted: O(n) and
  // parallel, where one sort of all 3n edges took most of a 1M-triangle voxelization.
  const size_t nv = mesh.vertices.size(), nt = mesh.triangles.size();
  bool valid = nv < size_t(UINT32_MAX);
  for (size_t t = 0; t < nt && valid; ++t)
    for (int k = 0; k < 3; ++k)
      if (mesh.triangles[t][k] < 0 || size_t(mesh.triangles[t][k]) >= nv) valid = false;
  EdgeCounts c;
  if (!valid) {  // indices outside the vertex array: count them as given (the old sort)
    std::vector<uint64_t> edges;
    edges.reserve(nt * 3);
    for (const auto& t : mesh.triangles)
      for (int k = 0; k < 3; ++k) {
        uint64_t a = uint32_t(t[k]), b = uint32_t(t[(k + 1) % 3]);
        if (a > b) std::swap(a, b);
        edges.push_back((a << 32) | b);
      }
    std::sort(edges.begin(), edges.end());
    for (size_t i = 0; i < edges.size();) {
      size_t j = i;
      while (j < edges.size() && edges[j] == edges[i]) ++j;
      if (j - i == 1) ++c.boundary;
      if (j - i > 2) ++c.nonManifold;
      i = j;
    }
    return c;
  }
  std::vector<uint32_t> start(nv + 1, 0);
  for (const auto& t : mesh.triangles)
    for (int k = 0; k < 3; ++k) ++start[size_t(std::min(t[k], t[(k + 1) % 3])) + 1];
  for (size_t v = 0; v < nv; ++v) start[v + 1] += start[v];
  std::vector<uint32_t> other(start[nv]);
  {
    std::vector<uint32_t> cur(start.begin(), start.end() - 1);
    for (const auto& t : mesh.triangles)
      for (int k = 0; k < 3; ++k) {
        const int a = t[k], b = t[(k + 1) % 3];
        other[cur[size_t(std::min(a, b))]++] = uint32_t(std::max(a, b));
      }
  }
  constexpr int64_t kChunk = 4096;
  const int64_t chunks = (int64_t(nv) + kChunk - 1) / kChunk;
  std::atomic<size_t> boundary{0}, nonManifold{0};
  parallelFor(
      chunks,
      [&](int64_t ch) {
        size_t bd = 0, nm = 0;
        const size_t v1 = std::min(nv, size_t(ch + 1) * kChunk);
        for (size_t v = size_t(ch) * kChunk; v < v1; ++v) {
          uint32_t* b = other.data() + start[v];
          uint32_t* e = other.data() + start[v + 1];
          std::sort(b, e);
          for (uint32_t* i = b; i < e;) {
            uint32_t* j = i;
            while (j < e && *j == *i) ++j;
            if (j - i == 1) ++bd;
            if (j - i > 2) ++nm;
            i = j;
          }
        }
        boundary += bd;
        nonManifold += nm;
      },
      2);
  c.boundary = boundary;
  c.nonManifold = nonManifold;
  return c;
}

VoxelBricks voxelizeBricksCpu(const Mesh& mesh, const GridSpec& spec, const VoxelizeOptions& opts) {
  const vox::Setup s = prepare(mesh, spec, opts);
  VoxelBricks out;
  out.table.assign(size_t(s.bx) * s.by * s.bz, kSdfBrickOutside);
  // Every byte of every allocated brick is written by its column (brickColumn): no zero fill,
  // so the pages are first touched by the threads that write them.
  out.pool.resize(s.allocated * kBV);
  const int64_t ncol = int64_t(s.bx) * s.by;
  parallelFor(
      ncol, [&](int64_t c) { brickColumn(s, int(c % s.bx), int(c / s.bx), out.table, out.pool); },
      2);
  return out;
}

VoxelBricks voxelizeBricksCuda(const Mesh& mesh, const GridSpec& spec,
                               const VoxelizeOptions& opts) {
#if defined(VOXCAM_HAVE_CUDA)
  VoxelBricks out;
  if (!opts.cudaHostSetup) {  // setup and binning on the device too (voxelize_setup.h)
    vox::voxelizeBricksDeviceMesh(mesh, spec, opts, out.table, out.pool);
    return out;
  }
  const vox::Setup s = prepare(mesh, spec, opts);
  vox::voxelizeBricksDevice(s, out.table, out.pool);
  return out;
#else
  (void)mesh, (void)spec, (void)opts;
  throw NotImplementedError("voxelize on CUDA: this build has no CUDA kernels");
#endif
}

namespace {

// The layout as SdfGrid::fromSdf would have built it from these bytes (it did, through probes,
// until the probing took most of the time): voxels of the far-face bricks outside the grid are 0,
// an allocated brick whose in-grid voxels are all 0 or all 255 becomes a tag, and the pool keeps
// brick order. Parallel per brick; the pool is compacted in place (ranks only move down).
SdfGrid adoptBricks(const GridSpec& spec, VoxelBricks&& bricks) {
  const int nx = spec.dims.x(), ny = spec.dims.y(), nz = spec.dims.z();
  const int bxn = (nx + kB - 1) / kB, byn = (ny + kB - 1) / kB;
  const size_t nb = bricks.table.size();
  const size_t nAlloc = bricks.pool.size() / kBV;
  std::vector<int64_t> owner(nAlloc, -1);
  for (size_t b = 0; b < nb; ++b)
    if (bricks.table[b] >= 2 && size_t(bricks.table[b] - 2) < nAlloc)
      owner[bricks.table[b] - 2] = int64_t(b);
  std::vector<uint8_t> keep(nAlloc, 0);
  parallelFor(
      int64_t(nAlloc),
      [&](int64_t p) {
        const int64_t b = owner[size_t(p)];
        if (b < 0) return;
        uint8_t* src = bricks.pool.data() + size_t(p) * kBV;
        const int bi = int(b % bxn), bj = int((b / bxn) % byn), bk = int(b / (int64_t(bxn) * byn));
        const int cx = std::min(kB, nx - kB * bi), cy = std::min(kB, ny - kB * bj),
                  cz = std::min(kB, nz - kB * bk);
        if (cx < kB || cy < kB || cz < kB)
          for (int k = 0; k < kB; ++k)
            for (int j = 0; j < kB; ++j)
              for (int i = 0; i < kB; ++i)
                if (i >= cx || j >= cy || k >= cz) src[i + kB * (j + kB * k)] = 0;
        const uint8_t first = src[0];
        bool uniform = first == 0 || first == 255;
        for (int l = 0; l < kBV && uniform; ++l)
          uniform = src[l] == first || (l % kB) >= cx || (l / kB) % kB >= cy || l / (kB * kB) >= cz;
        keep[size_t(p)] = uniform ? (first == 255 ? 2 : 1) : 0;  // 0: keep; 1/2: outside/inside
      },
      256);
  size_t kept = 0;
  std::vector<uint32_t> rank(nAlloc, 0);
  for (size_t p = 0; p < nAlloc; ++p) {
    if (owner[p] < 0) continue;
    if (keep[p] == 0) {
      rank[p] = uint32_t(kept++);
      bricks.table[size_t(owner[p])] = rank[p] + 2;
    } else {
      bricks.table[size_t(owner[p])] = keep[p] == 2 ? kSdfBrickInside : kSdfBrickOutside;
    }
  }
  if (kept != nAlloc) {
    BrickPool pool(kept * kBV);
    parallelFor(
        int64_t(nAlloc),
        [&](int64_t p) {
          if (owner[size_t(p)] < 0 || keep[size_t(p)] != 0) return;
          std::copy_n(bricks.pool.data() + size_t(p) * kBV, kBV,
                      pool.data() + size_t(rank[size_t(p)]) * kBV);
        },
        256);
    bricks.pool.swap(pool);
  }
  return SdfGrid::fromLayout(spec, std::move(bricks.table), std::move(bricks.pool));
}

}  // namespace

SdfGrid sdfGridFromBricks(const GridSpec& spec, const VoxelBricks& bricks) {
  VoxelBricks copy = bricks;
  return adoptBricks(spec, std::move(copy));
}

SdfGrid voxelize(const Mesh& mesh, const GridSpec& spec, const VoxelizeOptions& opts) {
  const Backend b = resolveBackend(opts.backend);
#if defined(VOXCAM_HAVE_CUDA)
  if (b == Backend::Cuda && !opts.cudaHostSetup) {
    // All on the device: the closed-mesh check, the bricks and adoptBricks' compaction; only the
    // kept bricks come back (vox::voxelizeGridDevice).
    validate(mesh, spec, false);
    EdgeCounts e;
    VoxelBricks bricks;
    std::shared_ptr<const SdfGridDeviceCopy> device;
    vox::voxelizeGridDevice(mesh, spec, opts, bricks.table, bricks.pool,
                            opts.checkClosed ? &e : nullptr, &device);
    throwIfOpen(e);
    if (!opts.hostCopy) return SdfGrid::onDeviceOnly(spec, std::move(device));
    SdfGrid g = SdfGrid::fromLayout(spec, std::move(bricks.table), std::move(bricks.pool));
    // The bytes stay on the device too: a ray cast of this grid on CUDA uploads nothing.
    g.attachDeviceCopy(std::move(device));
    return g;
  }
#endif
  validate(mesh, spec, opts.checkClosed);
  VoxelBricks bricks = b == Backend::Cuda ? voxelizeBricksCuda(mesh, spec, opts)
                                          : voxelizeBricksCpu(mesh, spec, opts);
  return adoptBricks(spec, std::move(bricks));
}

SdfGrid voxelize(const Mesh& mesh, const VoxelizeOptions& opts) {
  if (mesh.triangles.empty()) throw InputError("mesh has no triangles", "voxelize");
  return voxelize(mesh, specFor(mesh, opts), opts);
}

}  // namespace voxcam
