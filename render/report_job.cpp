#include "render/report_job.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "core/blank_spec.h"
#include "core/errors.h"
#include "core/mesh.h"
#include "core/progress.h"
#include "render/job_common.h"
#include "render/report_html.h"
#include "render/views.h"
#include "simulator/stock_io.h"

namespace voxcam::render {

namespace fs = std::filesystem;

namespace {

Vec3d isoDir() {
  const double el = degToRad(35.264), az = degToRad(45);
  return Vec3d(std::sin(az) * std::cos(el), -std::cos(az) * std::cos(el), std::sin(el));
}

std::string linesText(const nlohmann::json& lines) {
  std::string s;
  if (!lines.is_array()) return s;
  size_t n = 0;
  for (const auto& l : lines) {
    if (!l.is_number_integer()) continue;
    if (n == 6) {
      s += ", ...";
      break;
    }
    s += (n++ ? ", " : "") + std::to_string(l.get<int64_t>());
  }
  return s;
}

}  // namespace

std::vector<std::string> runReportJob(const ReportJobOptions& opts) {
  const auto t0 = std::chrono::steady_clock::now();
  const fs::path dir = opts.dir;
  if (opts.dir.empty() || !fs::is_directory(dir))
    throw InputError("not a directory", opts.dir.empty() ? "--dir" : opts.dir);
  if (opts.width < 16 || opts.height < 16 || opts.width > 8192 || opts.height > 8192)
    throw UsageError("image size outside 16..8192", "--size");
  std::vector<ViewSpec> views;
  for (const auto& v : opts.views) views.push_back(parseView(v));

  nlohmann::json metrics = detail::readJsonFile((dir / "metrics.json").string());
  const fs::path stockPath = dir / "stock.vxs";
  if (!fs::exists(stockPath)) throw InputError("no stock.vxs in the result directory", opts.dir);
  const simulator::Stock stock = simulator::loadStock(stockPath.string());
  const nlohmann::json inputs = metrics.value("inputs", nlohmann::json::object());

  const int steps = int(views.size()) + 3 + std::max(0, opts.closeups);
  std::unique_ptr<Progress> progress;
  if (opts.progress) progress = std::make_unique<Progress>("render", uint64_t(steps));
  auto tick = [&] {
    if (progress) progress->tick();
  };

  Renderer renderer;
  RenderMesh stockMesh = isoSurfaceMesh(stock.view());
  stockMesh.color = materialColor();
  const RenderMesh materialMesh = stockMesh;  // plain copy for the toolpath view
  tick();

  // Deviation colouring against the part, when the result names one.
  const std::string partPath = detail::jsonString(inputs, "part");
  std::optional<DeviationScale> scale;
  std::unique_ptr<Mesh> part;
  if (!partPath.empty()) {
    if (!fs::exists(partPath))
      throw InputError("part mesh named in metrics.json not found", partPath);
    part = std::make_unique<Mesh>(loadMesh(partPath));
    scale = deviationScaleFromMetrics(metrics);
    colorByDeviation(stockMesh, vertexDeviation(stockMesh, *part), *scale);
  }
  tick();

  // Fixtures (metrics "fixtures": box:… or mesh paths), grey in every view.
  std::vector<RenderMesh> fixtureMeshes;
  if (metrics.contains("fixtures") && metrics["fixtures"].is_array()) {
    for (const auto& f : metrics["fixtures"]) {
      if (!f.is_string()) continue;
      const BlankSpec b = BlankSpec::parse(f.get<std::string>());
      RenderMesh fm;
      if (b.kind == BlankSpec::Mesh) {
        if (!fs::exists(b.meshPath)) continue;  // moved since the run: not drawn
        fm = toRenderMesh(loadMesh(b.meshPath));
      } else {
        const Aabb bb = b.bounds();
        // Six faces, four vertices each, outward normals, counter-clockwise seen from outside.
        for (int axis = 0; axis < 3; ++axis)
          for (int side = 0; side < 2; ++side) {
            const int u = (axis + 1) % 3, v = (axis + 2) % 3;
            Vec3d n = Vec3d::Zero();
            n[axis] = side ? 1 : -1;
            const uint32_t base = uint32_t(fm.vertexCount());
            for (int q = 0; q < 4; ++q) {
              Vec3d p;
              p[axis] = side ? bb.max[axis] : bb.min[axis];
              const bool du = q == 1 || q == 2, dv = q >= 2;
              p[u] = du ? bb.max[u] : bb.min[u];
              p[v] = dv ? bb.max[v] : bb.min[v];
              fm.positions.insert(fm.positions.end(), {float(p.x()), float(p.y()), float(p.z())});
              fm.normals.insert(fm.normals.end(), {float(n.x()), float(n.y()), float(n.z())});
            }
            if (side)
              fm.indices.insert(fm.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
            else
              fm.indices.insert(fm.indices.end(), {base, base + 2, base + 1, base, base + 3, base + 2});
          }
        fm.closed = false;  // (winding checked by eye; seen from both sides either way)
      }
      fm.color = {150, 150, 155, 255};
      fixtureMeshes.push_back(std::move(fm));
    }
  }
  std::vector<const RenderMesh*> fixtures;
  for (const RenderMesh& f : fixtureMeshes) fixtures.push_back(&f);

  ReportContent content;
  content.metrics = metrics;
  content.glRenderer = renderer.glRenderer();
  if (scale) content.scale = *scale;
  content.hasScale = scale.has_value();

  std::vector<std::string> written;
  auto emit = [&](const std::string& name, const cv::Mat& img, const std::string& title) {
    const std::vector<uint8_t> png = encodePng(img);
    const fs::path p = dir / name;
    writeFileAtomic(p.string(), png.data(), png.size());
    written.push_back(p.string());
    content.images.push_back({name, title, png});
  };

  for (const auto& v : views) {
    ViewContent c;
    c.stock = &stockMesh;
    c.fixtures = fixtures;
    c.scale = scale;
    c.caption = (scale ? "deviation, " : "stock, ") + v.name + " view";
    emit(v.name + ".png", renderView(renderer, c, v, opts.width, opts.height), c.caption);
    tick();
  }

  // Toolpath on the plain stock.
  const std::string gcodePath = detail::jsonString(inputs, "gcode");
  if (!gcodePath.empty()) {
    if (!fs::exists(gcodePath))
      throw InputError("program named in metrics.json not found", gcodePath);
    const ToolpathLines tp = detail::loadToolpath(gcodePath, detail::jsonString(inputs, "units_in"),
                                                  std::max(0.2 * stock.spec().voxel, 0.002));
    ViewContent c;
    c.stock = &materialMesh;
    c.fixtures = fixtures;
    c.toolpath = &tp;
    c.caption = "toolpath on the cut stock, iso view";
    emit("toolpath.png", renderView(renderer, c, parseView("iso"), opts.width, opts.height),
         c.caption);
  }
  tick();

  // Close-ups of the worst gouges.
  const int cw = opts.closeupWidth > 0 ? opts.closeupWidth : std::max(320, opts.width / 2);
  const int ch = opts.closeupHeight > 0 ? opts.closeupHeight : std::max(240, opts.height / 2);
  if (metrics.contains("gouge") && metrics["gouge"].contains("worst") &&
      metrics["gouge"]["worst"].is_array()) {
    int k = 0;
    for (const auto& g : metrics["gouge"]["worst"]) {
      if (k >= opts.closeups) break;
      if (!g.contains("at") || !g["at"].is_array() || g["at"].size() != 3) continue;
      const Vec3d at(g["at"][0].get<double>(), g["at"][1].get<double>(), g["at"][2].get<double>());
      const double depth = g.value("depth_mm", 0.0);
      // The part's normal there when verify gives it, else the cut stock's own.
      Vec3d n = Vec3d::Zero();
      if (g.contains("normal") && g["normal"].is_array() && g["normal"].size() == 3)
        n = Vec3d(g["normal"][0].get<double>(), g["normal"][1].get<double>(),
                  g["normal"][2].get<double>());
      if (!(n.norm() > 1e-9)) {
        double gx, gy, gz;
        stock.view().gradient(at.x(), at.y(), at.z(), gx, gy, gz);
        n = Vec3d(-gx, -gy, -gz);
      }
      n = n.norm() > 1e-9 ? Vec3d(n.normalized()) : isoDir();
      const Vec3d eye = (n + 0.6 * isoDir()).normalized();
      const double half = std::max(20 * stock.spec().voxel, 2.0);
      ViewContent c;
      c.stock = &stockMesh;
      c.scale = scale;
      ++k;
      char cap[256];
      std::snprintf(cap, sizeof cap, "gouge %d: %s mm deep, lines %s", k, formatMm(depth).c_str(),
                    linesText(g.value("lines", nlohmann::json::array())).c_str());
      c.caption = cap;
      emit("closeup_" + std::to_string(k) + ".png",
           renderCloseUp(renderer, c, at, eye, half, cw, ch), c.caption);
      content.closeupOf.push_back(int(content.images.size()) - 1);
      tick();
    }
  }

  // The worst collisions: the cut stock around the contact with the whole tool assembly drawn
  // translucent at its pose (metrics collisions.events[].pose: the tip and the outline), the
  // contact ringed.
  if (metrics.contains("collisions") && metrics["collisions"].contains("events") &&
      metrics["collisions"]["events"].is_array()) {
    int k = 0;
    for (const auto& e : metrics["collisions"]["events"]) {
      if (k >= 3 || !e.contains("pose") || !e["pose"].contains("tip")) continue;
      const auto& pose = e["pose"];
      const Vec3d tip(pose["tip"][0].get<double>(), pose["tip"][1].get<double>(),
                      pose["tip"][2].get<double>());
      const Vec3d at(e["at"][0].get<double>(), e["at"][1].get<double>(), e["at"][2].get<double>());
      RenderMesh tool;
      tool.closed = false;
      constexpr int kSides = 48;
      double maxR = 0, top = 0;
      const auto& outline = pose["outline"];
      for (size_t q = 0; q + 1 < outline.size(); ++q) {
        const double z0 = outline[q][0].get<double>(), r0 = outline[q][1].get<double>();
        const double z1 = outline[q + 1][0].get<double>(), r1 = outline[q + 1][1].get<double>();
        maxR = std::max({maxR, r0, r1});
        top = std::max(top, z1);
        const uint32_t base = uint32_t(tool.vertexCount());
        for (int a = 0; a <= kSides; ++a) {
          const double th = 2 * kPi * a / kSides, cs = std::cos(th), sn = std::sin(th);
          // Outward normal of the cone piece (radial where it is a cylinder).
          Vec3d nrm(cs * (z1 - z0), sn * (z1 - z0), r0 - r1);
          if (nrm.norm() < 1e-12) nrm = Vec3d(0, 0, r0 > r1 ? 1 : -1);
          nrm.normalize();
          for (const auto& [z, rr] : {std::pair{z0, r0}, std::pair{z1, r1}}) {
            tool.positions.insert(tool.positions.end(),
                                  {float(tip.x() + rr * cs), float(tip.y() + rr * sn),
                                   float(tip.z() + z)});
            tool.normals.insert(tool.normals.end(), {float(nrm.x()), float(nrm.y()), float(nrm.z())});
          }
        }
        for (int a = 0; a < kSides; ++a) {
          const uint32_t i0 = base + uint32_t(2 * a), i1 = i0 + 2;
          tool.indices.insert(tool.indices.end(), {i0, i1, i0 + 1, i0 + 1, i1, i1 + 1});
        }
      }
      if (tool.indices.empty()) continue;
      ViewContent c;
      c.stock = &materialMesh;
      c.fixtures = fixtures;
      c.ghost = &tool;
      c.contactRed = true;
      ++k;
      const std::string cls = e.value("class", std::string("collision"));
      char cap[256];
      std::snprintf(cap, sizeof cap, "collision %d: %s of %s, line %d, %s mm deep", k, cls.c_str(),
                    e.value("tool", std::string("?")).c_str(), e.value("line", 0),
                    formatMm(e.value("depth_mm", 0.0)).c_str());
      c.caption = cap;
      const double half = std::max({2.5 * maxR, 0.6 * top, 10.0});
      emit("collision_" + std::to_string(k) + ".png",
           renderCloseUp(renderer, c, at, isoDir(), half, cw, ch), c.caption);
    }
  }

  // Developed map for cylinder blanks.
  const std::string blank = detail::jsonString(inputs, "blank");
  const fs::path devPath = dir / "deviation.bin";
  if (scale && !blank.empty() && blank.rfind("cyl:", 0) == 0 && fs::exists(devPath)) {
    const BlankSpec b = BlankSpec::parse(blank);
    const auto samples = readDeviationFile(devPath.string());
    const double ratio = std::clamp(2 * kPi * b.radius / (b.x1 - b.x0), 0.35, 1.2);
    const int h = std::max(120, int(opts.width * ratio * (1 - kColorBarFraction)));
    emit("developed.png", developedMap(samples, b.x0, b.x1, b.radius, *scale, opts.width, h),
         "developed deviation map (X × A)");
  }

  const double renderSeconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (opts.updateMetricsTiming) {
    if (!metrics.contains("timing_s") || !metrics["timing_s"].is_object())
      metrics["timing_s"] = nlohmann::json::object();
    metrics["timing_s"]["render"] = renderSeconds;
    const std::string text = metrics.dump(2) + "\n";
    writeFileAtomic((dir / "metrics.json").string(), text.data(), text.size());
    content.metrics = metrics;
  }
  content.renderSeconds = renderSeconds;

  const std::string html = reportHtml(content);
  const fs::path out = opts.output.empty() ? dir / "report.html" : fs::path(opts.output);
  writeFileAtomic(out.string(), html.data(), html.size());
  written.push_back(out.string());
  if (progress) progress->finish();
  return written;
}

}  // namespace voxcam::render
