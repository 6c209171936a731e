// voxcam run SCENE.json: plan, simulate, measure, render, report (issue 9).
#include "tools/cli/cli.h"

namespace voxcam::cli {

namespace {

struct RunOptions {
  std::string scene, out, gcode;
  bool noRender = false;
};

int runScene(const RunOptions& opts, Context& ctx) {
  (void)opts;
  (void)ctx;
  notImplemented("run", 9);
}

}  // namespace

void registerRun(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<RunOptions>();
  auto* cmd = app.add_subcommand("run", "Run a scene: plan, write G-code, simulate, measure, report");
  cmd->add_option("SCENE", o->scene, "Scene file (JSON)")->required();
  cmd->add_option("--out", o->out, "Output directory (default out/<scene>)");
  cmd->add_option("--gcode", o->gcode, "Verify this G-code instead of planning");
  cmd->add_flag("--no-render", o->noRender, "Skip images and report.html");
  ctx.on(cmd, [o, &ctx] { return runScene(*o, ctx); });
}

}  // namespace voxcam::cli
