#include "render/render_job.h"

#include <filesystem>

#include "core/blank_spec.h"
#include "core/errors.h"
#include "core/file_io.h"
#include "core/mesh.h"
#include "core/progress.h"
#include "render/job_common.h"
#include "render/views.h"
#include "simulator/stock_io.h"

namespace voxcam::render {

namespace fs = std::filesystem;

std::vector<std::string> runRenderJob(const RenderJobOptions& o) {
  if (o.views.empty()) throw UsageError("no view given", "--view");
  if (o.width < 16 || o.height < 16 || o.width > 8192 || o.height > 8192)
    throw UsageError("image size outside 16..8192", "--size");
  if (!o.color.empty() && o.color != "deviation" && o.color != "material")
    throw UsageError("bad colouring '" + o.color + "': expected deviation or material", "--color");
  if (o.tolerance && !(*o.tolerance > 0))
    throw UsageError("tolerance must be > 0 mm", "--tolerance");
  if (!o.dir.empty() && !fs::is_directory(o.dir)) throw InputError("not a directory", o.dir);
  std::vector<ViewSpec> views;
  for (const auto& v : o.views)
    views.push_back(v == "developed" || v == "unrolled" ? ViewSpec{"developed", 0, 0}
                                                        : parseView(v));

  const fs::path dir = o.dir;
  std::string metricsPath = o.metricsPath;
  if (metricsPath.empty() && !o.dir.empty() && fs::exists(dir / "metrics.json"))
    metricsPath = (dir / "metrics.json").string();
  nlohmann::json metrics = nlohmann::json::object();
  if (!metricsPath.empty()) metrics = detail::readJsonFile(metricsPath);
  const nlohmann::json inputs = metrics.value("inputs", nlohmann::json::object());

  std::string stockPath = o.stockPath;
  if (stockPath.empty() && !o.dir.empty()) stockPath = (dir / "stock.vxs").string();
  if (stockPath.empty() && !o.toolpathOnly)
    throw UsageError("no stock: give --stock STOCK.vxs or a result directory", "--stock");
  std::string partPath = o.partPath.empty() ? detail::jsonString(inputs, "part") : o.partPath;
  std::string gcodePath = o.gcodePath.empty() ? detail::jsonString(inputs, "gcode") : o.gcodePath;
  const bool wantToolpath = o.toolpath || o.toolpathOnly || !o.gcodePath.empty();
  if (wantToolpath && gcodePath.empty())
    throw UsageError("no program for the toolpath: give --gcode G.ngc", "--gcode");
  const std::string unitsIn =
      o.unitsIn.empty() ? detail::jsonString(inputs, "units_in") : o.unitsIn;
  const bool deviation = o.color == "deviation" || (o.color.empty() && !partPath.empty());
  if (deviation && partPath.empty())
    throw UsageError("deviation colouring needs the part: give --part PART.stl", "--color");
  if (o.ghost && partPath.empty())
    throw UsageError("the ghost needs the part: give --part PART.stl", "--ghost");

  std::optional<simulator::Stock> stock;
  if (!stockPath.empty() && (!o.toolpathOnly || deviation)) {
    if (!fs::exists(stockPath)) throw InputError("stock file not found", stockPath);
    stock = simulator::loadStock(stockPath);
  }
  const double voxel = stock ? stock->spec().voxel : 0.05;

  Renderer renderer;
  RenderMesh stockMesh, partMesh;
  std::optional<DeviationScale> scale;
  if (stock) {
    stockMesh = isoSurfaceMesh(stock->view());
    stockMesh.color = materialColor();
  }
  std::unique_ptr<Mesh> part;
  if (!partPath.empty() && (deviation || o.ghost)) {
    if (!fs::exists(partPath)) throw InputError("part mesh not found", partPath);
    part = std::make_unique<Mesh>(loadMesh(partPath));
    if (o.ghost) partMesh = toRenderMesh(*part);
  }
  if (deviation && stock) {
    const std::vector<float> dev = vertexDeviation(stockMesh, *part);
    scale = deviationScaleFromMetrics(metrics, o.tolerance);
    // Without metrics the extremes are those of the rendered surface.
    if (!metrics.contains("gouge") || !metrics.contains("residual")) {
      for (float d : dev) {
        if (-d > scale->maxGouge) scale->maxGouge = -d;
        if (d > scale->maxResidual) scale->maxResidual = d;
      }
    }
    colorByDeviation(stockMesh, dev, *scale);
  }
  ToolpathLines tp;
  if (wantToolpath) {
    if (!fs::exists(gcodePath)) throw InputError("program not found", gcodePath);
    tp = detail::loadToolpath(gcodePath, unitsIn, std::max(0.2 * voxel, 0.002));
  }

  // Output names: one view → the file (default DIR/<view>.png); several → a folder.
  std::vector<std::string> written;
  fs::path outDir;
  const bool single = views.size() == 1;
  if (!single) {
    outDir = o.output.empty() ? dir : fs::path(o.output);
    if (outDir.empty())
      throw UsageError("several views need -o FOLDER or a result directory", "-o");
    ensureOutputDir(outDir.string(), "-o folder");
  } else if (o.output.empty() && o.dir.empty()) {
    throw UsageError("no output: give -o OUT.png", "-o");
  }
  for (const auto& v : views) {
    // Ctrl-C: a view takes seconds at poster sizes (llvmpipe), so look between views; the CLI
    // removes what was written (removingOutputsOnCancel).
    if (cancelRequested()) throw CancelledError();
    cv::Mat img;
    if (v.name == "developed") {
      const std::string blank = detail::jsonString(inputs, "blank");
      if (blank.rfind("cyl:", 0) != 0 || o.dir.empty() || !fs::exists(dir / "deviation.bin"))
        throw UsageError(
            "the developed map needs a cylinder result directory (cyl: blank, "
            "deviation.bin)",
            "--view");
      const BlankSpec b = BlankSpec::parse(blank);
      DeviationScale s = scale ? *scale : deviationScaleFromMetrics(metrics, o.tolerance);
      img = developedMap(readDeviationFile((dir / "deviation.bin").string()), b.x0, b.x1, b.radius,
                         s, o.width, o.height);
    } else {
      ViewContent c;
      c.stock = stock ? &stockMesh : nullptr;
      c.ghost = o.ghost ? &partMesh : nullptr;
      c.toolpath = wantToolpath ? &tp : nullptr;
      c.toolpathOnly = o.toolpathOnly;
      c.scale = o.toolpathOnly ? std::nullopt : scale;
      c.caption = (o.toolpathOnly ? "toolpath, "
                   : scale        ? "deviation, "
                                  : "stock, ") +
                  v.name + " view";
      img = renderView(renderer, c, v, o.width, o.height);
    }
    if (cancelRequested()) throw CancelledError();
    const fs::path p = single ? (o.output.empty() ? dir / (v.name + ".png") : fs::path(o.output))
                              : outDir / (v.name + ".png");
    writePng(img, p.string());
    written.push_back(p.string());
  }
  return written;
}

}  // namespace voxcam::render
