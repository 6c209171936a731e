// voxcam render [DIR] [--stock S.vxs] [--part P.stl] [--gcode G.ngc] [--view V]... -o OUT.png:
// single off-screen images of a cut stock or a simulate/verify result (issue 8, render_job.h).
#include <cstdio>

#include "tools/cli/render_api.h"
#include "tools/cli/cli.h"

namespace voxcam::cli {

namespace {

struct RenderOptions {
  render::RenderJobOptions job;
  std::string size = "1280x960";
  double tolerance = 0;
};

int runRender(RenderOptions& opts, Context& ctx) {
  const auto [w, h] = renderApi().parseSize(opts.size);
  opts.job.width = w;
  opts.job.height = h;
  if (opts.tolerance != 0) opts.job.tolerance = opts.tolerance;
  for (const auto& f : renderApi().runRenderJob(opts.job))
    if (!ctx.quiet) std::printf("%s\n", f.c_str());
  return 0;
}

}  // namespace

void registerRender(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<RenderOptions>();
  auto* cmd = app.add_subcommand(
      "render",
      "Render PNG images of a cut stock (coloured by deviation from the part, or plain), "
      "optionally with the part as a ghost and the toolpath, off-screen (OSMesa)");
  cmd->add_option("DIR", o->job.dir,
                  "Result directory written by simulate/verify/run: supplies stock.vxs, "
                  "metrics.json and the part and program its inputs name");
  cmd->add_option("--stock", o->job.stockPath, "Cut stock (.vxs); default DIR/stock.vxs");
  cmd->add_option("--part", o->job.partPath,
                  "Part mesh (STL/OBJ/PLY/3MF, mm): colours the stock by deviation");
  cmd->add_option("--gcode", o->job.gcodePath, "Overlay this program's toolpath");
  cmd->add_option("--units-in", o->job.unitsIn, "Units at program start (default mm)")
      ->check(CLI::IsMember({"mm", "inch"}));
  cmd->add_option("--metrics", o->job.metricsPath,
                  "metrics.json for the colour scale (default DIR/metrics.json)");
  cmd->add_option("--view", o->job.views,
                  "iso | top | front | right | left | back | bottom | AZ,EL (degrees) | "
                  "developed (cylinder results); repeatable (default iso)")
      ->expected(1)
      ->take_all();
  cmd->add_option("--size", o->size, "Image size WxH in pixels (default 1280x960)");
  cmd->add_option("--color", o->job.color,
                  "deviation (needs the part) | material (default: deviation when a part is known)")
      ->check(CLI::IsMember({"deviation", "material"}));
  cmd->add_option("--tolerance", o->tolerance,
                  "Colour limits in mm: green within +-T (default: the checks of metrics.json)")
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--ghost", o->job.ghost, "Show the part as a translucent ghost");
  cmd->add_flag("--toolpath", o->job.toolpath,
                "Overlay the toolpath (the program of --gcode or of DIR): rapids dashed orange, "
                "feeds violet");
  cmd->add_flag("--toolpath-only", o->job.toolpathOnly, "Draw the toolpath alone, without stock");
  cmd->add_option("-o,--out", o->job.output,
                  "Output PNG (one view; default DIR/<view>.png) or folder (several views)");
  ctx.on(cmd, [o, &ctx] {
    return removingOutputsOnCancel({o->job.output}, [&] { return runRender(*o, ctx); });
  });
}

}  // namespace voxcam::cli
