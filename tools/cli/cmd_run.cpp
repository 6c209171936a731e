// voxcam run SCENE.json: plan (or take the scene's G-code), simulate, measure, render, report
// (tools/cli/run_job.h); exit 0 pass, 1 acceptance failed, 2 bad input.
#include <cstdio>
#include <filesystem>

#include "core/errors.h"
#include "tools/cli/cli.h"
#include "tools/cli/run_job.h"
#include "tools/scene/scene.h"

namespace voxcam::cli {

namespace {

struct RunCmdOptions {
  std::string scene, out, gcode, machine;
  double voxel = 0, planVoxel = 0;
  bool noRender = false;
};

double num(const nlohmann::json& j, const char* a, const char* b) {
  if (!j.contains(a) || !j[a].is_object() || !j[a].contains(b) || !j[a][b].is_number()) return 0;
  return j[a][b].get<double>();
}

int runCmd(const RunCmdOptions& o, Context& ctx) {
  scene::Scene s = scene::loadScene(o.scene);
  if (!o.gcode.empty()) {
    if (!std::filesystem::is_regular_file(o.gcode))
      throw InputError("G-code file not found", SourceLocation{o.gcode});
    s.gcode = std::filesystem::absolute(o.gcode).lexically_normal().string();
    s.operations.clear();
    if (s.part.kind == scene::PartSource::FromRelief)
      throw UsageError("--gcode needs a scene whose part is a mesh or generated, not from_relief",
                       "--gcode");
  }
  if (!o.machine.empty()) s.machine.profile = gcode::readMachineProfile(o.machine);
  if (o.voxel > 0) s.voxel = o.voxel;
  if (o.planVoxel > 0) s.planVoxel = o.planVoxel;
  else if (o.voxel > 0) s.planVoxel = o.voxel;

  scene::RunOptions ro;
  ro.outDir = o.out;
  ro.backend = ctx.backend == "auto" ? "" : ctx.backend;
  ro.render = !o.noRender;
  ro.progress = !ctx.quiet;
  const scene::RunResult r = scene::runScene(s, ro);
  if (!ctx.quiet) {
    const auto& m = r.metrics;
    std::printf("%s: %s  gouge max %.4f mm, scallop max %.4f mm, residual max %.4f mm, uncut %.1f mm2\n",
                s.name.c_str(), r.pass ? "PASS" : "FAIL", num(m, "gouge", "max_depth_mm"),
                num(m, "scallop", "max_mm"), num(m, "residual", "max_mm"),
                num(m, "uncut", "area_mm2"));
    std::printf("  program %s\n  results %s/metrics.json, junit.xml\n", r.gcodePath.c_str(),
                r.outDir.c_str());
    if (!r.reportPath.empty()) std::printf("  report  %s\n", r.reportPath.c_str());
  }
  return r.pass ? 0 : 1;
}

}  // namespace

void registerRun(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<RunCmdOptions>();
  auto* cmd = app.add_subcommand(
      "run", "Run a scene: plan, write G-code, simulate, measure, render, report (exit 1 on fail)");
  cmd->add_option("SCENE", o->scene, "Scene file (JSON, see README 'Scenes')")->required();
  cmd->add_option("--out", o->out, "Output directory (default out/<scene name>)");
  cmd->add_option("--gcode", o->gcode, "Verify this G-code instead of planning");
  cmd->add_option("--machine", o->machine,
                  "MACHINE.json instead of the scene's machine block (rapids, acceleration, "
                  "tool change, travel limits)");
  cmd->add_option("--voxel", o->voxel, "Override simulation.voxel (and plan_voxel), mm")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--plan-voxel", o->planVoxel, "Override simulation.plan_voxel, mm")
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--no-render", o->noRender, "Skip images and report.html");
  ctx.on(cmd, [o, &ctx] {
    // Without --out the results go to out/<scene name>: guard out/ (removed only if created now).
    return withOutputs({{o->out.empty() ? std::string("out") : o->out, true, "--out"}},
                       [&] { return runCmd(*o, ctx); });
  });
}

}  // namespace voxcam::cli
