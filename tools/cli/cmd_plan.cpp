// voxcam plan: voxel planner, part mesh -> G-code (issue 4).
#include <cmath>
#include <cstdio>

#include "core/cutter.h"
#include "core/errors.h"
#include "planner/plan_job.h"
#include "tools/cli/cli.h"

namespace voxcam::cli {

namespace {

struct PlanOptions {
  std::string part, finish, rough, blank, out;
  double voxel = 0, stepover = 0, stepdown = 0, allowance = 0, angle = 0;
  double safeZ = 0;
  bool safeZSet = false;
  // Issue 4 options beyond INTERFACES.md's minimum.
  double scallop = 0, roughStepover = 0, feed = 1000, plungeFeed = 300, spindle = 10000;
  double ramp = 0, roughFeed = 0;
  bool climb = false, conventional = false;
  bool allowanceSet = false;
  std::string post = "linuxcnc", voxelize = "exact";
  std::string strategy = "raster";  // planner/steep_shallow.h
  double steepAngle = 45, contourStep = 0;
};

int runPlan(const PlanOptions& opts, Context& ctx) {
  // Options CLI11 checks for sign only, or not at all, still must be finite (nan is a double).
  const std::pair<const char*, double> numbers[] = {
      {"--voxel", opts.voxel},         {"--stepover", opts.stepover},
      {"--scallop", opts.scallop},     {"--stepdown", opts.stepdown},
      {"--allowance", opts.allowance}, {"--angle", opts.angle},
      {"--safe-z", opts.safeZ},        {"--rough-stepover", opts.roughStepover},
      {"--feed", opts.feed},           {"--rough-feed", opts.roughFeed},
      {"--plunge-feed", opts.plungeFeed}, {"--spindle", opts.spindle},
      {"--ramp", opts.ramp},           {"--steep-angle", opts.steepAngle},
      {"--contour-step", opts.contourStep}};
  for (const auto& [name, v] : numbers)
    if (!std::isfinite(v)) throw UsageError(std::string(name) + " must be a finite number", "plan");
  planner::PlanOptions p;
  p.partPath = opts.part;
  p.voxel = opts.voxel;
  p.voxelizeMethod = opts.voxelize == "paper" ? VoxelizeMethod::Supersample : VoxelizeMethod::NarrowBand;
  p.finishTool = opts.finish;
  if (opts.stepover <= 0 && opts.scallop <= 0) throw UsageError("give --stepover S or --scallop H", "plan");
  p.stepover = opts.stepover;
  p.scallop = opts.scallop;
  p.angleDeg = opts.angle;
  if (opts.climb && opts.conventional) throw UsageError("--climb and --conventional exclude each other", "plan");
  p.milling = opts.climb ? planner::Milling::Climb
                         : opts.conventional ? planner::Milling::Conventional : planner::Milling::Zigzag;
  p.roughTool = opts.rough;
  p.stepdown = opts.stepdown;
  // Roughing stepover defaults to 40 % of the rough tool's diameter when not given.
  p.roughStepover = opts.roughStepover;
  if (!opts.rough.empty() && p.roughStepover <= 0) p.roughStepover = 0.4 * Cutter::parse(opts.rough).diameter();
  if (!opts.rough.empty() && opts.stepdown <= 0) throw UsageError("--rough needs --stepdown D", "plan");
  if (opts.allowanceSet) p.allowance = opts.allowance;
  p.blank = opts.blank;
  if (opts.safeZSet) p.safeZ = opts.safeZ;
  p.feed = opts.feed;
  if (opts.roughFeed > 0) p.roughFeed = opts.roughFeed;
  p.plungeFeed = opts.plungeFeed;
  p.spindle = opts.spindle;
  p.rampAngleDeg = opts.ramp;
  p.strategy = planner::parseFinishStrategy(opts.strategy);
  p.steepAngleDeg = opts.steepAngle;
  p.contourStep = opts.contourStep;
  p.post = planner::parsePostDialect(opts.post);
  p.backend = ctx.resolvedBackend();
  p.outPath = opts.out;
  const planner::PlanResult r = planner::planJob(p);
  if (!ctx.quiet)
    std::fprintf(stderr, "voxcam: plan: %zu rough + %zu finish CL points (stepover %.4g mm) on %s in %.2f s -> %s\n",
                 r.stats.roughPoints, r.stats.finishPoints, r.stats.finishInterval, backendName(r.stats.backend),
                 r.stats.totalS, opts.out.c_str());
  return 0;
}

}  // namespace

void registerPlan(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<PlanOptions>();
  auto* cmd = app.add_subcommand("plan", "Plan roughing and finishing toolpaths for a part");
  cmd->add_option("--part", o->part, "Part mesh (STL, OBJ, PLY, 3MF), mm")->required();
  cmd->add_option("--voxel", o->voxel, "Voxel edge, mm")->required()->check(CLI::PositiveNumber);
  cmd->add_option("--finish", o->finish, "Finishing TOOL (e.g. ball:6)")->required();
  auto* stepover = cmd->add_option("--stepover", o->stepover, "Finishing stepover, mm")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--scallop", o->scallop, "Target scallop height instead of --stepover, mm")
      ->check(CLI::PositiveNumber)
      ->excludes(stepover);
  auto* rough = cmd->add_option("--rough", o->rough, "Roughing TOOL (e.g. flat:10)");
  cmd->add_option("--stepdown", o->stepdown, "Roughing stepdown, mm")
      ->needs(rough)
      ->check(CLI::PositiveNumber);
  cmd->add_option("--allowance", o->allowance, "Stock left by roughing, mm")
      ->needs(rough)
      ->check(CLI::NonNegativeNumber)
      ->each([o](const std::string&) { o->allowanceSet = true; });
  cmd->add_option("--rough-stepover", o->roughStepover, "Roughing stepover, mm (default 40 % of D)")
      ->needs(rough)
      ->check(CLI::PositiveNumber);
  cmd->add_option("--blank", o->blank,
                  "BLANK: box:x0,y0,z0,x1,y1,z1 | cyl:x0,x1,radius | mesh path (default: part box)");
  cmd->add_option("--angle", o->angle, "Raster angle in the XY plane, degrees (default 0)");
  cmd->add_option("--safe-z", o->safeZ, "Rapid height, mm (default: above the blank)")
      ->each([o](const std::string&) { o->safeZSet = true; });
  cmd->add_flag("--climb", o->climb, "One-way raster, climb milling (M3 spindle)");
  cmd->add_flag("--conventional", o->conventional, "One-way raster, conventional milling");
  cmd->add_option("--feed", o->feed, "Cutting feed, mm/min (default 1000)")->check(CLI::PositiveNumber);
  cmd->add_option("--rough-feed", o->roughFeed, "Roughing feed, mm/min (default: --feed)")
      ->needs(rough)
      ->check(CLI::PositiveNumber);
  cmd->add_option("--plunge-feed", o->plungeFeed, "Plunge feed, mm/min (default 300)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--spindle", o->spindle, "Spindle speed, rpm (default 10000)")->check(CLI::PositiveNumber);
  cmd->add_option("--ramp", o->ramp, "Entry ramp angle, degrees (default 0: plunge)")
      ->check(CLI::Range(0.0, 89.0));
  cmd->add_option("--post", o->post, "Post: linuxcnc, grbl, fanuc (default linuxcnc)")
      ->check(CLI::IsMember({"linuxcnc", "grbl", "fanuc"}));
  cmd->add_option("--voxelize", o->voxelize,
                  "Voxelizer: exact (narrow-band distance, default) or paper (8x supersampled)")
      ->check(CLI::IsMember({"exact", "paper"}));
  cmd->add_option("--strategy", o->strategy,
                  "Finishing: raster (default) or steep_and_shallow (raster on shallow cells, "
                  "constant-z contours on cells steeper than --steep-angle)")
      ->check(CLI::IsMember({"raster", "steep_and_shallow"}));
  cmd->add_option("--steep-angle", o->steepAngle,
                  "steep_and_shallow: slope in degrees beyond which contours cut (default 45)")
      ->check(CLI::Range(1.0, 89.0));
  cmd->add_option("--contour-step", o->contourStep,
                  "steep_and_shallow: mm between contour levels (default stepover x sin(steep angle))")
      ->check(CLI::PositiveNumber);
  cmd->add_option("-o,--output", o->out, "Output G-code file")->required();
  ctx.on(cmd, [o, &ctx] {
    return withOutputs({{o->out, false, "-o"}}, [&] { return runPlan(*o, ctx); });
  });
}

}  // namespace voxcam::cli
