// voxcam verify: G-code + part + blank + spec -> verdict, metrics, report (issue 6).
#include "tools/cli/cli.h"

namespace voxcam::cli {

namespace {

struct VerifyOptions {
  std::string gcode, part, blank, spec, out, unitsIn = "mm";
  std::vector<std::string> tools;
  double voxel = 0;
  bool noRender = false;
};

int runVerify(const VerifyOptions& opts, Context& ctx) {
  (void)opts;
  (void)ctx;
  notImplemented("verify", 6);
}

}  // namespace

void registerVerify(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<VerifyOptions>();
  auto* cmd = app.add_subcommand(
      "verify", "Simulate G-code and measure gouge, scallop and residual against the part");
  cmd->add_option("--gcode", o->gcode, "G-code program")->required();
  cmd->add_option("--part", o->part, "Part mesh (STL, OBJ, PLY, 3MF), mm")->required();
  cmd->add_option("--blank", o->blank, "BLANK: box:x0,y0,z0,x1,y1,z1 | cyl:x0,x1,radius | mesh path")
      ->required();
  cmd->add_option("--tool", o->tools, "TOOL, or T1=TOOL per tool number (repeatable)")
      ->required()
      ->allow_extra_args(false);
  cmd->add_option("--voxel", o->voxel, "Voxel edge, mm")->required()->check(CLI::PositiveNumber);
  cmd->add_option("--spec", o->spec, "Acceptance limits (SPEC.json)");
  cmd->add_option("--units-in", o->unitsIn, "Units at program start (default mm)")
      ->check(CLI::IsMember({"mm", "inch"}));
  cmd->add_flag("--no-render", o->noRender, "Skip images and report.html");
  cmd->add_option("--out", o->out, "Output directory (metrics.json, junit.xml, report.html, *.png)")
      ->required();
  ctx.on(cmd, [o, &ctx] { return runVerify(*o, ctx); });
}

}  // namespace voxcam::cli
