// voxcam simulate: replay G-code on a voxel blank; writes metrics.json and the cut stock (issue 5).
#include "simulator/simulate_job.h"
#include "tools/cli/cli.h"

namespace voxcam::cli {

namespace {

struct SimulateOptions {
  std::string gcode, blank, out, unitsIn = "mm";
  std::vector<std::string> tools;
  ProgramArgs program;
  double voxel = 0;
  CollideArgs collide;
  std::string engagement, material;
  bool engagementSummary = false;
  int flutes = 0;
  double spindle = 0;
};

int runSimulate(const SimulateOptions& opts, Context& ctx) {
  simulator::SimulateJobOptions job;
  job.gcodePath = opts.gcode;
  job.blank = opts.blank;
  job.outDir = opts.out;
  job.tools = opts.tools;
  job.voxel = opts.voxel;
  job.unitsIn = opts.unitsIn;
  job.program = programSetup(opts.program);
  job.backend = parseBackend(ctx.backend);
  job.progress = !ctx.quiet;
  job.collide.toolLibrary = opts.collide.toolLibrary;
  job.collide.fixtures = opts.collide.fixtures;
  if (opts.collide.holderClearance >= 0)
    job.collide.holderClearanceMm = opts.collide.holderClearance;
  job.collide.rapidDogleg = opts.collide.rapidDogleg;
  job.engagementPath = opts.engagement;
  job.engagement = opts.engagementSummary || !opts.engagement.empty();
  job.flutes = opts.flutes;
  job.spindleRpm = opts.spindle;
  job.material = opts.material;
  simulator::runSimulateJob(job);
  return 0;
}

}  // namespace

void registerSimulate(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<SimulateOptions>();
  auto* cmd = app.add_subcommand("simulate", "Replay a G-code program on a voxel blank");
  cmd->add_option("--gcode", o->gcode, "G-code program")->required();
  cmd->add_option("--blank", o->blank,
                  "BLANK: box:x0,y0,z0,x1,y1,z1 | cyl:x0,x1,radius | mesh path | auto[:MARGIN] "
                  "(the program's header stock, else its cutting extents + MARGIN mm, default 1)")
      ->required();
  cmd->add_option("--tool", o->tools,
                  "TOOL (ball:6, flat:10, bull:10:1, vee:6:90, taper:D:d:deg, JSON); several "
                  "tools as T1=ball:6 --tool T2=flat:10; without it, the tools the program's "
                  "header comments define (Fusion, FreeCAD, CAMotics style)")
      ->allow_extra_args(false);
  cmd->add_option("--voxel", o->voxel, "Voxel edge, mm")->required()->check(CLI::PositiveNumber);
  cmd->add_option("--units-in", o->unitsIn, "Units at program start (default mm)")
      ->check(CLI::IsMember({"mm", "inch"}));
  addProgramOptions(cmd, o->program);
  cmd->add_option("--out", o->out, "Output directory (metrics.json, cut stock)")->required();
  addCollideOptions(cmd, o->collide);
  cmd->add_option("--engagement", o->engagement,
                  "OUT.jsonl: one JSON line per move of its engagement (ae, ap, angle, chip "
                  "thickness, MRR; README: engagement); also adds metrics' \"engagement\" block. "
                  "CPU removal");
  cmd->add_flag("--engagement-summary", o->engagementSummary,
                "Only metrics' per-tool \"engagement\" block (CPU removal)");
  cmd->add_option("--flutes", o->flutes, "Flute count for the chip thickness (default: the tool's)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--spindle", o->spindle,
                  "Spindle rpm for the chip thickness (default: the "
                  "program's S)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--material", o->material,
                  "Material for the power estimate: aluminium-6061 | steel-1045 | p20 | MAT.json");
  ctx.on(cmd, [o, &ctx] {
    return withOutputs({{o->out, true, "--out"}, {o->engagement, false, "--engagement"}},
                       [&] { return runSimulate(*o, ctx); });
  });
}

}  // namespace voxcam::cli
