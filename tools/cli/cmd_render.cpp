// voxcam render DIR: off-screen images of a simulate/verify result (issue 8).
#include "tools/cli/cli.h"

namespace voxcam::cli {

namespace {

struct RenderOptions {
  std::string dir, out, size = "1280x960", gcode;
  std::vector<std::string> views{"iso"};
};

int runRender(const RenderOptions& opts, Context& ctx) {
  (void)opts;
  (void)ctx;
  notImplemented("render", 8);
}

}  // namespace

void registerRender(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<RenderOptions>();
  auto* cmd = app.add_subcommand("render", "Render images (PNG) of a simulate or verify result");
  cmd->add_option("DIR", o->dir, "Result directory written by simulate/verify/run")->required();
  cmd->add_option("--out", o->out, "Where to write the images (default DIR)");
  cmd->add_option("--view", o->views, "Views: iso, top, front, unrolled, all (repeatable)");
  cmd->add_option("--size", o->size, "Image size WxH (default 1280x960)");
  cmd->add_option("--gcode", o->gcode, "Overlay this program's toolpath");
  ctx.on(cmd, [o, &ctx] { return runRender(*o, ctx); });
}


}  // namespace voxcam::cli
