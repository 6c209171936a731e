#include "render/scene_build.h"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <atomic>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "core/file_io.h"
#include "core/marching_cubes.h"
#include "core/mesh_query.h"
#include "core/parallel.h"
#include "gcode/arc.h"

namespace voxcam::render {

namespace {

// Area-weighted face normals summed per vertex (unnormalised).
std::vector<Vec3d> faceNormalSums(const Mesh& mesh) {
  std::vector<Vec3d> n(mesh.vertices.size(), Vec3d::Zero());
  for (const auto& t : mesh.triangles) {
    const Vec3d a = mesh.vertices[t[0]], b = mesh.vertices[t[1]], c = mesh.vertices[t[2]];
    const Vec3d fn = (b - a).cross(c - a);
    for (int k = 0; k < 3; ++k) n[t[k]] += fn;
  }
  return n;
}

RenderMesh fill(const Mesh& mesh, const std::vector<Vec3d>& normals) {
  RenderMesh r;
  r.positions.resize(mesh.vertices.size() * 3);
  r.normals.resize(mesh.vertices.size() * 3);
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Vec3d n = normals[i].norm() > 0 ? Vec3d(normals[i].normalized()) : Vec3d(0, 0, 1);
    for (int k = 0; k < 3; ++k) {
      r.positions[3 * i + k] = float(mesh.vertices[i][k]);
      r.normals[3 * i + k] = float(n[k]);
    }
  }
  r.indices.resize(mesh.triangles.size() * 3);
  for (size_t t = 0; t < mesh.triangles.size(); ++t)
    for (int k = 0; k < 3; ++k) r.indices[3 * t + k] = uint32_t(mesh.triangles[t][k]);
  return r;
}

}  // namespace

RenderMesh isoSurfaceMesh(const SdfGridView& grid) {
  const Mesh mesh = marchingCubes(grid);
  std::vector<Vec3d> n = faceNormalSums(mesh);
  parallelFor(int64_t(mesh.vertices.size()), [&](int64_t i) {
    const Vec3d& p = mesh.vertices[size_t(i)];
    double gx, gy, gz;
    grid.gradient(p.x(), p.y(), p.z(), gx, gy, gz);
    const Vec3d g(-gx, -gy, -gz);
    // The gradient is smooth across cells (the mesh's facets are not); keep the facet normal only
    // where the gradient is degenerate or points against it (thin features, grid edge).
    if (g.norm() > 1e-9 && g.dot(n[size_t(i)]) > 0) n[size_t(i)] = g;
  });
  return fill(mesh, n);
}

RenderMesh toRenderMesh(const Mesh& mesh) { return fill(mesh, faceNormalSums(mesh)); }

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using CgalTriangle = K::Triangle_3;
using TriIterator = std::vector<CgalTriangle>::const_iterator;
using TriTree =
    CGAL::AABB_tree<CGAL::AABB_traits<K, CGAL::AABB_triangle_primitive<K, TriIterator>>>;

}  // namespace

std::vector<float> vertexDeviation(const RenderMesh& m, const Mesh& part) {
  // One closest-point query per vertex; its sign from the closest triangle's outward normal when
  // the closest point lies inside that face (the common case), else from MeshQuery's ray-parity
  // vote (closest point on an edge or vertex, where a face normal can mislead).
  const MeshQuery q(part);
  std::vector<CgalTriangle> tris;
  tris.reserve(part.triangles.size());
  for (size_t t = 0; t < part.triangles.size(); ++t) {
    const Vec3d a = part.corner(t, 0), b = part.corner(t, 1), c = part.corner(t, 2);
    CgalTriangle tri(K::Point_3(a.x(), a.y(), a.z()), K::Point_3(b.x(), b.y(), b.z()),
                     K::Point_3(c.x(), c.y(), c.z()));
    if (!tri.is_degenerate()) tris.push_back(tri);
  }
  TriTree tree(tris.cbegin(), tris.cend());
  tree.build();
  tree.accelerate_distance_queries();
  static std::atomic<uint64_t> generations{0};
  const uint64_t generation = ++generations;
  std::vector<float> d(m.vertexCount());
  parallelFor(
      int64_t(d.size()),
      [&](int64_t i) {
        const K::Point_3 p(m.positions[3 * i], m.positions[3 * i + 1], m.positions[3 * i + 2]);
        // Neighbouring vertices (marching-cubes order) are close: the previous answer of this
        // thread
        // is a good hint, sparing the KD-tree search most of the time.
        // (A per-call generation, not the tree's address: a later tree may reuse the address
        // while an old hint points into freed triangles.)
        thread_local uint64_t hintGeneration = 0;
        thread_local TriTree::Point_and_primitive_id hint;
        if (hintGeneration != generation)
          hint = tree.closest_point_and_primitive(p), hintGeneration = generation;
        else
          hint = tree.closest_point_and_primitive(p, hint);
        const auto [c, it] = hint;
        const CgalTriangle& t = *it;
        const Vec3d a(t[0].x(), t[0].y(), t[0].z()), b(t[1].x(), t[1].y(), t[1].z()),
            e(t[2].x(), t[2].y(), t[2].z()), cp(c.x(), c.y(), c.z()), pp(p.x(), p.y(), p.z());
        const double dist = (pp - cp).norm();
        const Vec3d n = (b - a).cross(e - a);
        const double area2 = n.squaredNorm();
        // Barycentric coordinates of the closest point.
        const double wa = (b - cp).cross(e - cp).dot(n) / area2,
                     wb = (e - cp).cross(a - cp).dot(n) / area2;
        const double wc = 1 - wa - wb;
        constexpr double kInterior = 1e-6;
        double sign;
        if (dist < 1e-12)
          sign = 0;
        else if (wa > kInterior && wb > kInterior && wc > kInterior)
          sign = (pp - cp).dot(n) >= 0 ? 1 : -1;
        else
          sign = q.inside(pp) ? -1 : 1;
        d[size_t(i)] = float(sign * dist);
      },
      256);
  return d;
}

void colorByDeviation(RenderMesh& m, const std::vector<float>& dev, const DeviationScale& s) {
  m.colors.resize(m.vertexCount() * 4);
  for (size_t i = 0; i < m.vertexCount(); ++i) {
    const Rgba c = i < dev.size() ? deviationColor(dev[i], s) : Rgba{128, 128, 128, 255};
    std::memcpy(&m.colors[4 * i], c.data(), 4);
  }
}

ToolpathLines toolpathLines(const gcode::MoveList& moves, double chordTol) {
  ToolpathLines out;
  out.rapids.color = {255, 140, 0, 255};
  out.rapids.dashed = true;
  out.rapids.width = 1.3f;
  out.feeds.color = {110, 40, 170, 255};
  out.feeds.width = 1.5f;
  // The tip in the stock's frame: turned by A about X, or by B about Y (q[3] holds B then), the
  // simulator's convention (simulator/rotary_table.h).
  bool aboutY = false;
  auto toStock = [&aboutY](const Vec4d& q) {
    const double a = degToRad(q[3]), c = std::cos(a), s = std::sin(a);
    if (aboutY) return Vec3d(s * q[2] + c * q[0], q[1], c * q[2] - s * q[0]);
    return Vec3d(q[0], c * q[1] - s * q[2], s * q[1] + c * q[2]);
  };
  auto push = [&](RenderLines& l, const Vec4d& a, const Vec4d& b) {
    const int n = std::max(1, int(std::ceil(std::abs(b[3] - a[3]) / 2.0)));
    Vec3d prev = toStock(a);
    for (int k = 1; k <= n; ++k) {
      const Vec3d cur = toStock(a + (b - a) * (double(k) / n));
      for (int j = 0; j < 3; ++j) l.positions.push_back(float(prev[j]));
      for (int j = 0; j < 3; ++j) l.positions.push_back(float(cur[j]));
      prev = cur;
    }
  };
  gcode::Move turnedB;
  for (const auto& move : moves) {
    if (move.fromUnknown) continue;
    aboutY = move.fromBC[0] != 0.0 || move.toBC[0] != 0.0;
    if (aboutY) {
      turnedB = move;
      turnedB.from[3] = move.fromBC[0];
      turnedB.to[3] = move.toBC[0];
    }
    const gcode::Move& m = aboutY ? turnedB : move;
    if (m.kind == gcode::MoveKind::Rapid) {
      push(out.rapids, m.from, m.to);
    } else if (m.kind == gcode::MoveKind::Feed) {
      push(out.feeds, m.from, m.to);
    } else {
      Vec4d prev = m.from;
      for (const Vec4d& p : gcode::linearizeArc(m, chordTol)) {
        push(out.feeds, prev, p);
        prev = p;
      }
    }
  }
  return out;
}

namespace {
constexpr char kDevMagic[8] = {'V', 'X', 'D', 'E', 'V', '1', 0, 0};
static_assert(sizeof(DeviationSample) == 32);
}  // namespace

std::vector<DeviationSample> readDeviationFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError("cannot open deviation samples", path);
  char magic[8];
  uint64_t count = 0;
  f.read(magic, 8);
  f.read(reinterpret_cast<char*>(&count), 8);
  if (!f || std::memcmp(magic, kDevMagic, 8) != 0)
    throw InputError("not a deviation samples file (expected header VXDEV1)", path);
  f.seekg(0, std::ios::end);
  const auto size = uint64_t(f.tellg());
  if (size < 16 || (size - 16) / 32 < count)
    throw InputError(
        "deviation samples file truncated: header says " + std::to_string(count) + " samples",
        path);
  f.seekg(16);
  std::vector<DeviationSample> s(count);
  if (count) f.read(reinterpret_cast<char*>(s.data()), std::streamsize(count * 32));
  if (!f) throw InputError("cannot read deviation samples", path);
  return s;
}

void writeDeviationFile(const std::string& path, const std::vector<DeviationSample>& s) {
  writeFileAtomic(
      path,
      [&](std::ostream& f) {
        const uint64_t n = s.size();
        f.write(kDevMagic, 8);
        f.write(reinterpret_cast<const char*>(&n), 8);
        if (n) f.write(reinterpret_cast<const char*>(s.data()), std::streamsize(n * 32));
      },
      "deviation samples");
}

cv::Mat developedMap(const std::vector<DeviationSample>& samples, double x0, double x1,
                     double radius, const DeviationScale& scale, int width, int height) {
  (void)radius;
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const double fs = std::clamp(height / 900.0, 0.32, 1.2);
  const int thick = std::max(1, int(std::lround(fs * 1.6)));
  const int barW = int(width * kColorBarFraction);
  const int left = int(80 * fs) + 10, bottom = int(50 * fs) + 10, top = int(64 * fs) + 10;
  const cv::Rect plot(left, top, std::max(8, width - left - barW - int(20 * fs)),
                      std::max(8, height - top - bottom));
  const int pw = plot.width, ph = plot.height;
  std::vector<float> minDev(size_t(pw) * ph, std::numeric_limits<float>::infinity());
  std::vector<double> sum(size_t(pw) * ph, 0.0);
  std::vector<int> cnt(size_t(pw) * ph, 0);
  for (const auto& s : samples) {
    if (std::abs(s.n[0]) > 0.8 || !std::isfinite(s.deviation)) continue;  // end faces
    double ang = radToDeg(std::atan2(-double(s.p[1]), double(s.p[2])));
    if (ang < 0) ang += 360;
    const int c = int((s.p[0] - x0) / (x1 - x0) * pw), r = int(ang / 360.0 * ph);
    if (c < 0 || c >= pw || r < 0 || r >= ph) continue;
    const size_t k = size_t(r) * pw + c;
    minDev[k] = std::min(minDev[k], s.deviation);
    sum[k] += s.deviation;
    ++cnt[k];
  }
  std::vector<float> val(size_t(pw) * ph, std::numeric_limits<float>::quiet_NaN());
  for (size_t k = 0; k < val.size(); ++k)
    if (cnt[k]) val[k] = minDev[k] < -scale.gougeLimit ? minDev[k] : float(sum[k] / cnt[k]);
  // Fill gaps between samples from filled neighbours (a few passes, deterministic).
  for (int pass = 0; pass < 12; ++pass) {
    std::vector<float> next = val;
    bool changed = false;
    for (int r = 0; r < ph; ++r)
      for (int c = 0; c < pw; ++c) {
        const size_t k = size_t(r) * pw + c;
        if (!std::isnan(val[k])) continue;
        double acc = 0;
        int n = 0;
        const int nb[4][2] = {{0, 1}, {0, -1}, {1, 0}, {-1, 0}};
        for (const auto& d : nb) {
          const int rr = (r + d[0] + ph) % ph, cc = c + d[1];  // angle wraps around
          if (cc < 0 || cc >= pw) continue;
          const float v = val[size_t(rr) * pw + cc];
          if (!std::isnan(v)) acc += v, ++n;
        }
        if (n) next[k] = float(acc / n), changed = true;
      }
    val.swap(next);
    if (!changed) break;
  }
  for (int r = 0; r < ph; ++r)
    for (int c = 0; c < pw; ++c) {
      const float v = val[size_t(r) * pw + c];
      const Rgba col = std::isnan(v) ? Rgba{225, 225, 225, 255} : deviationColor(v, scale);
      img.at<cv::Vec3b>(plot.y + r, plot.x + c) = cv::Vec3b(col[2], col[1], col[0]);
    }
  cv::rectangle(img, plot, {40, 40, 40}, 1);
  // Axes: A every 90°, X at about 6 round ticks.
  for (int a = 0; a <= 360; a += 90) {
    const int y = plot.y + int(std::lround(a / 360.0 * ph));
    cv::line(img, {plot.x - 6, y}, {plot.x, y}, {30, 30, 30}, thick);
    cv::putText(img, std::to_string(a), {plot.x - int(60 * fs) - 6, y + int(6 * fs)},
                cv::FONT_HERSHEY_SIMPLEX, 0.5 * fs, {20, 20, 20}, thick, cv::LINE_AA);
  }
  const double span = x1 - x0;
  const double raw = span / 6, mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double step = raw / mag < 2 ? 2 * mag : raw / mag < 5 ? 5 * mag : 10 * mag;
  for (double x = std::ceil(x0 / step) * step; x <= x1 + 1e-9; x += step) {
    const int px = plot.x + int(std::lround((x - x0) / span * pw));
    cv::line(img, {px, plot.y + ph}, {px, plot.y + ph + 6}, {30, 30, 30}, thick);
    cv::putText(img, formatMm(x), {px - int(12 * fs), plot.y + ph + int(26 * fs) + 6},
                cv::FONT_HERSHEY_SIMPLEX, 0.5 * fs, {20, 20, 20}, thick, cv::LINE_AA);
  }
  cv::putText(img, "X mm", {plot.x + pw / 2 - int(20 * fs), height - 6}, cv::FONT_HERSHEY_SIMPLEX,
              0.55 * fs, {20, 20, 20}, thick, cv::LINE_AA);
  cv::putText(img, "A deg", {4, plot.y - int(8 * fs)}, cv::FONT_HERSHEY_SIMPLEX, 0.55 * fs,
              {20, 20, 20}, thick, cv::LINE_AA);
  drawCaption(img, "developed deviation map (X x A)");
  drawColorBar(img, cv::Rect(width - barW, top, barW - 4, ph), scale);
  return img;
}

}  // namespace voxcam::render
