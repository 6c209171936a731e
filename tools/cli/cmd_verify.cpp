// voxcam verify: G-code + part + blank + spec -> verdict, metrics, report (issue 6).
// The job itself is simulator::runVerifyJob (simulator/verify_job.h); images and report.html come
// from render::runReportJob on the files it leaves in --out, unless --no-render.
#include <chrono>
#include <iostream>

#include "core/errors.h"
#include "simulator/job_common.h"
#include "simulator/verify_job.h"
#include "tools/cli/cli.h"
#include "tools/cli/render_api.h"

namespace voxcam::cli {

namespace {

struct VerifyOptions {
  std::string gcode, part, partSurface, blank, spec, out, unitsIn = "mm";
  std::vector<std::string> tools;
  ProgramArgs program;
  double voxel = 0;
  bool noRender = false;
  CollideArgs collide;
};

int runVerify(const VerifyOptions& opts, Context& ctx) {
  if (opts.part.empty() == opts.partSurface.empty())
    throw UsageError(opts.part.empty() ? "give the part: --part PART.stl or --part-surface SURF.stl"
                                       : "--part and --part-surface exclude each other",
                     "see 'voxcam verify --help'");
  simulator::VerifyJobOptions job;
  job.gcodePath = opts.gcode;
  job.partPath = opts.part.empty() ? opts.partSurface : opts.part;
  job.partSurface = !opts.partSurface.empty();
  job.blank = opts.blank;
  job.outDir = opts.out;
  job.tools = opts.tools;
  job.voxel = opts.voxel;
  job.unitsIn = opts.unitsIn;
  job.program = programSetup(opts.program);
  job.specPath = opts.spec;
  job.backend = parseBackend(ctx.backend);
  job.progress = !ctx.quiet;
  job.collide.toolLibrary = opts.collide.toolLibrary;
  job.collide.fixtures = opts.collide.fixtures;
  if (opts.collide.holderClearance >= 0)
    job.collide.holderClearanceMm = opts.collide.holderClearance;
  job.collide.rapidDogleg = opts.collide.rapidDogleg;
  const simulator::VerifyResult r = simulator::runVerifyJob(job);
  if (!opts.noRender) {
    // Render step: images + report.html from the verify directory; its time goes into
    // metrics.json's timing_s.render.
    const auto t0 = std::chrono::steady_clock::now();
    render::ReportJobOptions ro;
    ro.dir = opts.out;
    ro.progress = !ctx.quiet;
    ro.updateMetricsTiming = false;  // written once below
    renderApi().runReportJob(ro);
    const double tRender =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    nlohmann::json m = r.metrics;
    m["timing_s"]["render"] = tRender;
    simulator::writeJsonFile(opts.out + "/metrics.json", m);
  }
  if (!ctx.quiet) {
    const nlohmann::json& m = r.metrics;
    std::cout << "verdict: " << m["verdict"].get<std::string>() << "\n";
    for (const auto& c : m["checks"])
      std::cout << "  " << (c["pass"].get<bool>() ? "pass" : "FAIL") << "  "
                << c["name"].get<std::string>() << ": " << c["value"].get<double>()
                << (c["name"].get<std::string>().starts_with("collisions.") ? "" : " mm")
                << " (limit " << c["limit"].get<double>()
                << (c["name"].get<std::string>().starts_with("collisions.") ? ")\n" : " mm)\n");
  }
  return r.pass ? 0 : 1;
}

}  // namespace

void registerVerify(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<VerifyOptions>();
  auto* cmd = app.add_subcommand(
      "verify", "Simulate G-code and measure gouge, scallop and residual against the part");
  cmd->add_option("--gcode", o->gcode, "G-code program")->required();
  cmd->add_option("--part", o->part,
                  "Part mesh (STL, OBJ, PLY, 3MF), mm: a closed solid, or an open surface "
                  "single-valued in Z (taken as --part-surface, with a notice)");
  cmd->add_option("--part-surface", o->partSurface,
                  "The part as an open surface single-valued in Z (a height field without sides "
                  "or bottom): measured as the solid below it");
  cmd->add_option("--blank", o->blank,
                  "BLANK: box:x0,y0,z0,x1,y1,z1 | cyl:x0,x1,radius | mesh path | auto[:MARGIN] "
                  "(the program's header stock, else its cutting extents + MARGIN mm, default 1)")
      ->required();
  cmd->add_option("--tool", o->tools, "TOOL, or T1=TOOL per tool number (repeatable)")
      ->required()
      ->allow_extra_args(false);
  cmd->add_option("--voxel", o->voxel, "Voxel edge, mm")->required()->check(CLI::PositiveNumber);
  cmd->add_option("--spec", o->spec,
                  "Acceptance limits (SPEC.json: max_gouge_mm, max_scallop_mm, max_residual_mm, "
                  "ignore_uncut); default 0.005 / 0.02 / 0.35 / false");
  addProgramOptions(cmd, o->program);
  cmd->add_option("--units-in", o->unitsIn, "Units at program start (default mm)")
      ->check(CLI::IsMember({"mm", "inch"}));
  cmd->add_flag("--no-render", o->noRender, "Skip images and report.html");
  cmd->add_option("--out", o->out,
                  "Output directory (metrics.json, junit.xml, stock.vxs, deviation.bin, "
                  "report.html, *.png)")
      ->required();
  addCollideOptions(cmd, o->collide);
  ctx.on(cmd, [o, &ctx] {
    return withOutputs({{o->out, true, "--out"}}, [&] { return runVerify(*o, ctx); });
  });
}

}  // namespace voxcam::cli
