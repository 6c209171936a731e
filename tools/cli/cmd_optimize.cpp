// voxcam optimize: feeds from the simulated engagement (issue 25). The job is
// simulator::runOptimizeJob (simulator/optimize_job.h); report.html from its metrics.
#include "simulator/optimize_job.h"
#include "simulator/optimize_report.h"
#include "tools/cli/cli.h"

namespace voxcam::cli {

namespace {

struct OptimizeOptions {
  std::string gcode, blank, out, unitsIn = "mm", material;
  std::vector<std::string> tools;
  ProgramArgs program;
  double voxel = 0, chipLoad = 0, mrr = 0, minFeed = 0, maxFeed = 0, airFeed = 0;
  double minSegment = 1, tolerance = 0.1, spindle = 0;
  int flutes = 0;
};

int runOptimize(const OptimizeOptions& o, Context& ctx) {
  simulator::OptimizeJobOptions job;
  job.gcodePath = o.gcode;
  job.blank = o.blank;
  job.outDir = o.out;
  job.tools = o.tools;
  job.voxel = o.voxel;
  job.unitsIn = o.unitsIn;
  job.program = programSetup(o.program);
  job.backend = parseBackend(ctx.backend);
  job.progress = !ctx.quiet;
  job.chipLoadMm = o.chipLoad;
  job.mrrMm3Min = o.mrr;
  job.material = o.material;
  job.minFeed = o.minFeed;
  job.maxFeed = o.maxFeed;
  job.airFeed = o.airFeed;
  job.minSegmentMm = o.minSegment;
  job.tolerance = o.tolerance;
  job.flutes = o.flutes;
  job.spindleRpm = o.spindle;
  const nlohmann::json m = simulator::runOptimizeJob(job);
  simulator::writeOptimizeReport(m, o.out + "/report.html");
  return m.value("verdict", "fail") == "pass" ? 0 : 1;
}

}  // namespace

void registerOptimize(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<OptimizeOptions>();
  auto* cmd = app.add_subcommand(
      "optimize",
      "Feeds from the simulated engagement: hold a chip load or removal rate, air "
      "feed in air; proves the optimised program cuts the same stock");
  cmd->add_option("--gcode", o->gcode, "G-code program (never overwritten)")->required();
  cmd->add_option("--blank", o->blank, "BLANK (as simulate)")->required();
  cmd->add_option("--tool", o->tools, "TOOL (as simulate); JSON tools may give \"flutes\"")
      ->allow_extra_args(false);
  cmd->add_option("--voxel", o->voxel, "Voxel edge, mm")->required()->check(CLI::PositiveNumber);
  cmd->add_option("--units-in", o->unitsIn, "Units at program start (default mm)")
      ->check(CLI::IsMember({"mm", "inch"}));
  addProgramOptions(cmd, o->program);
  cmd->add_option("--chip-load", o->chipLoad, "Target max chip thickness hex, mm per tooth");
  cmd->add_option("--mrr", o->mrr, "Target material removal rate, mm³/min");
  cmd->add_option("--material", o->material,
                  "aluminium-6061 | steel-1045 | p20 | MAT.json ({\"kc1_1\", \"mc\", "
                  "\"chip_load_mm\", \"max_power_kw\"}): its chip load and power limit");
  cmd->add_option("--min-feed", o->minFeed, "Lowest feed written, mm/min (default 1)");
  cmd->add_option("--max-feed", o->maxFeed,
                  "Highest feed written, mm/min (default: the machine's max feed, else 4x the "
                  "program's highest)");
  cmd->add_option("--air-feed", o->airFeed, "Feed of moves that cut nothing (default: max feed)");
  cmd->add_option("--min-segment", o->minSegment, "Shortest piece a split leaves, mm (default 1)");
  cmd->add_option("--tolerance", o->tolerance,
                  "Relative feed change worth a new F or a split (default 0.1)");
  cmd->add_option("--flutes", o->flutes, "Flute count (default: the tool's \"flutes\")");
  cmd->add_option("--spindle", o->spindle, "Spindle rpm (default: the program's S)");
  cmd->add_option("--out", o->out, "Output directory: optimized.ngc, metrics.json, report.html")
      ->required();
  ctx.on(cmd, [o, &ctx] {
    return withOutputs({{o->out, true, "--out"}}, [&] { return runOptimize(*o, ctx); });
  });
}

}  // namespace voxcam::cli
