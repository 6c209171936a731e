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
  s.tris.resize(nt);
  for (size_t t = 0; t < nt; ++t) {
    const Vec3d a = mesh.corner(t, 0), b = mesh.corner(t, 1), c = mesh.corner(t, 2);
    for (int k = 0; k < 3; ++k) {
      s.tris[t].a[k] = a[k];
      s.tris[t].b[k] = b[k];
      s.tris[t].c[k] = c[k];
    }
  }
  // CSR binning by brick column: count, prefix, fill.
  const size_t ncol = size_t(s.bx) * s.by;
  std::vector<uint32_t> count(ncol + 1, 0);
  std::vector<int> range(nt * 4);
  const size_t nbricks = ncol * s.bz;
  s.alloc.assign(nbricks, 0);
  for (size_t t = 0; t < nt; ++t) {
    const vox::Tri& tr = s.tris[t];
    double lo[3], hi[3];
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min({tr.a[k], tr.b[k], tr.c[k]}) - s.band;
      hi[k] = std::max({tr.a[k], tr.b[k], tr.c[k]}) + s.band;
    }
    int i0, i1, j0, j1, k0, k1;
    vox::voxelRange(lo[0], hi[0], s.ox, s.voxel, s.nx, i0, i1);
    vox::voxelRange(lo[1], hi[1], s.oy, s.voxel, s.ny, j0, j1);
    vox::voxelRange(lo[2], hi[2], s.oz, s.voxel, s.nz, k0, k1);
    int* r = &range[t * 4];
    if (i1 < i0 || j1 < j0 || k1 < k0) {
      r[0] = 1;
      r[1] = 0;
      continue;
    }
    r[0] = i0 / kB;
    r[1] = i1 / kB;
    r[2] = j0 / kB;
    r[3] = j1 / kB;
    for (int cj = r[2]; cj <= r[3]; ++cj)
      for (int ci = r[0]; ci <= r[1]; ++ci) {
        ++count[size_t(ci) + size_t(s.bx) * cj];
        for (int cz = k0 / kB; cz <= k1 / kB; ++cz)
          s.alloc[size_t(ci) + size_t(s.bx) * (cj + size_t(s.by) * cz)] = 1;
      }
  }
  s.colStart.assign(ncol + 1, 0);
  for (size_t c = 0; c < ncol; ++c) s.colStart[c + 1] = s.colStart[c] + count[c];
  s.colTris.resize(s.colStart[ncol]);
  std::vector<uint32_t> fill(s.colStart.begin(), s.colStart.end() - 1);
  for (size_t t = 0; t < nt; ++t) {
    const int* r = &range[t * 4];
    for (int cj = r[2]; cj <= r[3] && r[0] <= r[1]; ++cj)
      for (int ci = r[0]; ci <= r[1]; ++ci) s.colTris[fill[size_t(ci) + size_t(s.bx) * cj]++] = uint32_t(t);
  }
  s.poolIndex.assign(nbricks, 0);
  size_t n = 0;
  for (size_t b = 0; b < nbricks; ++b)
    if (s.alloc[b]) s.poolIndex[b] = uint32_t(n++);
  s.allocated = n;
  return s;
}

// Crossings of the sub-columns of one brick column, sorted per sub-column (CSR).
struct ColumnCrossings {
  std::vector<uint32_t> start;
  std::vector<double> z;
  const double* at(int c, int& n) const {
    n = int(start[c + 1] - start[c]);
    return z.data() + start[c];
  }
};

void columnCrossings(const vox::Setup& s, int cbx, int cby, ColumnCrossings& out) {
  const int S = s.sub, side = kB * S;
  const int ncols = side * side;
  std::vector<std::pair<int, double>> hits;
  const size_t col = size_t(cbx) + size_t(s.bx) * cby;
  const double sv = s.voxel / S;
  // Sub-column (u, v) sits at voxel centre + subOffset: world = origin + voxel·(i + off).
  const double x0 = s.ox + s.voxel * (cbx * kB + vox::subOffset(0, S));
  const double y0 = s.oy + s.voxel * (cby * kB + vox::subOffset(0, S));
  for (uint32_t q = s.colStart[col]; q < s.colStart[col + 1]; ++q) {
    const vox::Tri& t = s.tris[s.colTris[q]];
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
        if (vox::columnCrossing(t, px, py, &z)) hits.emplace_back(u + side * v, z);
      }
  }
  std::sort(hits.begin(), hits.end());
  out.start.assign(ncols + 1, 0);
  out.z.resize(hits.size());
  for (size_t h = 0; h < hits.size(); ++h) {
    ++out.start[hits[h].first + 1];
    out.z[h] = hits[h].second;
  }
  for (int c = 0; c < ncols; ++c) out.start[c + 1] += out.start[c];
}

void brickColumn(const vox::Setup& s, int cbx, int cby, std::vector<uint32_t>& table,
                 std::vector<uint8_t>& pool) {
  ColumnCrossings cc;
  columnCrossings(s, cbx, cby, cc);
  const int S = s.sub, side = kB * S;
  const size_t col = size_t(cbx) + size_t(s.bx) * cby;
  std::vector<double> d2(kBV);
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
      std::fill(d2.begin(), d2.end(), kInf);
      const double zlo = s.oz + s.voxel * (cbz * kB), zhi = zlo + s.voxel * (kB - 1);
      for (uint32_t q = s.colStart[col]; q < s.colStart[col + 1]; ++q) {
        const vox::Tri& t = s.tris[s.colTris[q]];
        double lo[3], hi[3];
        for (int k = 0; k < 3; ++k) {
          lo[k] = std::min({t.a[k], t.b[k], t.c[k]}) - s.band;
          hi[k] = std::max({t.a[k], t.b[k], t.c[k]}) + s.band;
        }
        if (hi[2] < zlo || lo[2] > zhi) continue;
        int i0, i1, j0, j1, k0, k1;
        vox::voxelRange(lo[0], hi[0], s.ox, s.voxel, s.nx, i0, i1);
        vox::voxelRange(lo[1], hi[1], s.oy, s.voxel, s.ny, j0, j1);
        vox::voxelRange(lo[2], hi[2], s.oz, s.voxel, s.nz, k0, k1);
        i0 = std::max(i0, cbx * kB), i1 = std::min(i1, cbx * kB + kB - 1);
        j0 = std::max(j0, cby * kB), j1 = std::min(j1, cby * kB + kB - 1);
        k0 = std::max(k0, cbz * kB), k1 = std::min(k1, cbz * kB + kB - 1);
        // The distance to the triangle's plane bounds the distance to the triangle from below:
        // voxels farther than the band or than their current best skip the exact query.
        double nrm[3] = {(t.b[1] - t.a[1]) * (t.c[2] - t.a[2]) - (t.b[2] - t.a[2]) * (t.c[1] - t.a[1]),
                         (t.b[2] - t.a[2]) * (t.c[0] - t.a[0]) - (t.b[0] - t.a[0]) * (t.c[2] - t.a[2]),
                         (t.b[0] - t.a[0]) * (t.c[1] - t.a[1]) - (t.b[1] - t.a[1]) * (t.c[0] - t.a[0])};
        const double nl = std::sqrt(vox::dot3(nrm, nrm));
        const bool planar = nl > 0;
        if (planar)
          for (double& c : nrm) c /= nl;
        const double band2 = s.band * s.band;
        // Columns cross the band around the plane over a z-range of ±band/|n_z|: loop over it only
        // (voxels outside are skipped by the plane test anyway).
        const bool steep = !planar || std::abs(nrm[2]) < 0.05;
        for (int j = j0; j <= j1; ++j)
          for (int i = i0; i <= i1; ++i) {
            int ka = k0, kb = k1;
            if (!steep) {
              const double x = s.ox + s.voxel * i, y = s.oy + s.voxel * j;
              const double zc = t.a[2] - (nrm[0] * (x - t.a[0]) + nrm[1] * (y - t.a[1])) / nrm[2];
              const double half = s.band / std::abs(nrm[2]);
              ka = std::max(k0, int(std::floor((zc - half - s.oz) / s.voxel)));
              kb = std::min(k1, int(std::ceil((zc + half - s.oz) / s.voxel)));
            }
            for (int k = ka; k <= kb; ++k) {
              const double p[3] = {s.ox + s.voxel * i, s.oy + s.voxel * j, s.oz + s.voxel * k};
              const int l = (i - cbx * kB) + kB * ((j - cby * kB) + kB * (k - cbz * kB));
              if (planar) {
                const double pd = nrm[0] * (p[0] - t.a[0]) + nrm[1] * (p[1] - t.a[1]) + nrm[2] * (p[2] - t.a[2]);
                const double pd2 = pd * pd;
                if (pd2 > band2 || pd2 >= d2[l]) continue;
              }
              d2[l] = std::min(d2[l], vox::pointTriangleDist2(p, t));
            }
          }
      }
      for (int lk = 0; lk < kB; ++lk)
        for (int lj = 0; lj < kB; ++lj)
          for (int li = 0; li < kB; ++li) {
            const int l = li + kB * (lj + kB * lk);
            int n;
            const double* zs = cc.at(li + side * lj, n);
            const double z = s.oz + s.voxel * (cbz * kB + lk);
            const double d = std::min(std::sqrt(d2[l]), s.band);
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
    throw InputError("voxel size must be a positive number of mm, got " + std::to_string(opts.voxel),
                     "--voxel");
  const double margin =
      opts.margin >= 0 ? opts.margin : 0.5 * opts.rampVoxels * opts.voxel + 2 * opts.voxel;
  return GridSpec::covering(mesh.bounds(), opts.voxel, margin, opts.rampVoxels);
}

void validate(const Mesh& mesh, const GridSpec& spec, const VoxelizeOptions& opts) {
  if (mesh.triangles.empty()) throw InputError("mesh has no triangles", "voxelize");
  if (opts.checkClosed) {
    const EdgeCounts e = countOpenEdges(mesh);
    if (e.boundary || e.nonManifold)
      throw InputError("mesh is not closed (" + std::to_string(e.boundary) + " boundary edges, " +
                           std::to_string(e.nonManifold) +
                           " non-manifold edges): voxelizing needs a watertight solid; repair it "
                           "first (voxcam mesh --repair cannot fill holes)",
                       "voxelize");
  }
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
  std::snprintf(what, sizeof what, "voxelizing %zu triangles at %.4g mm", mesh.triangles.size(), spec.voxel);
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
  std::vector<uint64_t> edges;
  edges.reserve(mesh.triangles.size() * 3);
  for (const auto& t : mesh.triangles)
    for (int k = 0; k < 3; ++k) {
      uint64_t a = uint32_t(t[k]), b = uint32_t(t[(k + 1) % 3]);
      if (a > b) std::swap(a, b);
      edges.push_back((a << 32) | b);
    }
  std::sort(edges.begin(), edges.end());
  EdgeCounts c;
  for (size_t i = 0; i < edges.size();) {
    size_t j = i;
    while (j < edges.size() && edges[j] == edges[i]) ++j;
    if (j - i == 1) ++c.boundary;
    if (j - i > 2) ++c.nonManifold;
    i = j;
  }
  return c;
}

VoxelBricks voxelizeBricksCpu(const Mesh& mesh, const GridSpec& spec, const VoxelizeOptions& opts) {
  const vox::Setup s = prepare(mesh, spec, opts);
  VoxelBricks out;
  out.table.assign(size_t(s.bx) * s.by * s.bz, kSdfBrickOutside);
  out.pool.assign(s.allocated * kBV, 0);
  const int64_t ncol = int64_t(s.bx) * s.by;
  parallelFor(
      ncol, [&](int64_t c) { brickColumn(s, int(c % s.bx), int(c / s.bx), out.table, out.pool); },
      2);
  return out;
}

VoxelBricks voxelizeBricksCuda(const Mesh& mesh, const GridSpec& spec, const VoxelizeOptions& opts) {
#if defined(VOXCAM_HAVE_CUDA)
  const vox::Setup s = prepare(mesh, spec, opts);
  VoxelBricks out;
  vox::voxelizeBricksDevice(s, out.table, out.pool);
  return out;
#else
  (void)mesh, (void)spec, (void)opts;
  throw NotImplementedError("voxelize on CUDA: this build has no CUDA kernels");
#endif
}

SdfGrid sdfGridFromBricks(const GridSpec& spec, const VoxelBricks& bricks) {
  // Goes through SdfGrid::fromSdf, which probes super-brick centres, then brick centres (grid
  // coordinate 8b + 3.5), then voxel centres of the bricks left undecided. Answers: 0 ("near,
  // look closer") at any probe but a brick centre; ±1e9 at the centre of a uniform brick, 0 at an
  // allocated one; the exact byte at voxel centres (decode∘encode is the identity on bytes).
  // A direct table/pool constructor on SdfGrid would avoid the probes and the second copy.
  const int bxn = (spec.dims.x() + kB - 1) / kB, byn = (spec.dims.y() + kB - 1) / kB;
  const double w = spec.rampHalfWidth();
  const double ox = spec.origin.x(), oy = spec.origin.y(), oz = spec.origin.z(), iv = 1.0 / spec.voxel;
  const int dims[3] = {spec.dims.x(), spec.dims.y(), spec.dims.z()};
  auto sdf = [&](const Vec3d& p) -> double {
    const double g[3] = {(p.x() - ox) * iv, (p.y() - oy) * iv, (p.z() - oz) * iv};
    int ijk[3];
    bool centre = true, brickCentre = true;
    for (int a = 0; a < 3; ++a) {
      const double f = std::floor(g[a]);
      const double frac = g[a] - f;
      if (frac > 1e-3 && frac < 1 - 1e-3) centre = false;
      const double m = g[a] - kB * std::floor(g[a] * (1.0 / kB));
      if (std::abs(m - 0.5 * (kB - 1)) > 1e-3) brickCentre = false;
      const int idx = brickCentre && !centre ? int(f) : int(frac < 0.5 ? f : f + 1);
      ijk[a] = std::clamp(idx, 0, dims[a] - 1);
    }
    if (!centre && !brickCentre) return 0.0;
    if (brickCentre && !centre)
      for (int a = 0; a < 3; ++a) ijk[a] = std::clamp(int(std::floor(g[a])), 0, dims[a] - 1);
    const size_t b = size_t(ijk[0] / kB) + size_t(bxn) * (ijk[1] / kB + size_t(byn) * (ijk[2] / kB));
    const uint32_t t = bricks.table[b];
    if (t == kSdfBrickOutside) return 1e9;
    if (t == kSdfBrickInside) return -1e9;
    if (!centre) return 0.0;
    const int l = ijk[0] % kB + kB * (ijk[1] % kB + kB * (ijk[2] % kB));
    return (128.0 - double(bricks.pool[size_t(t - 2) * kBV + l])) * w / 128.0;  // SdfGrid::decode
  };
  return SdfGrid::fromSdf(spec, sdf);
}

SdfGrid voxelize(const Mesh& mesh, const GridSpec& spec, const VoxelizeOptions& opts) {
  validate(mesh, spec, opts);
  const Backend b = resolveBackend(opts.backend);
  const VoxelBricks bricks =
      b == Backend::Cuda ? voxelizeBricksCuda(mesh, spec, opts) : voxelizeBricksCpu(mesh, spec, opts);
  return sdfGridFromBricks(spec, bricks);
}

SdfGrid voxelize(const Mesh& mesh, const VoxelizeOptions& opts) {
  if (mesh.triangles.empty()) throw InputError("mesh has no triangles", "voxelize");
  return voxelize(mesh, specFor(mesh, opts), opts);
}

}  // namespace voxcam
