// voxcam relief: image -> relief toolpath, flat or wrapped on a cylinder (issue 7). The options map
// onto relief::ReliefJobOptions (planner/relief/relief_job.h); the pipeline lives there.
#include <malloc.h>

#include <cstdio>

#include "core/errors.h"
#include "planner/relief/relief_job.h"
#include "planner/relief/relief_pipeline.h"
#include "tools/cli/cli.h"

namespace voxcam::cli {

namespace {

struct ReliefCliOptions {
  relief::ReliefJobOptions job;
  double height = 0, cylinderRadius = 0, scallop = 0;
  bool summaryJson = false;
};

int runRelief(ReliefCliOptions& o, Context& ctx) {
  relief::ReliefJobOptions j = o.job;
  if (o.height > 0) j.height = o.height;
  if (o.cylinderRadius > 0) j.cylinderRadius = o.cylinderRadius;
  if (o.scallop > 0) j.scallop = o.scallop;
  if (!(j.stepover > 0) && !j.scallop)
    throw UsageError("give --stepover S or --scallop H", "relief");
  if (!j.roughTool.empty() && !(j.stepdown > 0))
    throw UsageError("--rough needs --stepdown D", "--stepdown");
  j.progress = !ctx.quiet;
  j.estimateCycle = o.summaryJson;  // only the JSON summary shows it
  // Keep freed big buffers in the heap for reuse: fresh pages cost a fault each, which dominates
  // the relief pipeline's allocation-heavy steps on a VM (measured: ~18 % of its time).
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  relief::reserveHugePageHeap(size_t(512) << 20);
  const nlohmann::json summary = relief::runReliefJob(j);
  if (o.summaryJson) std::printf("%s\n", summary.dump(2).c_str());
  if (!ctx.quiet) {
    const auto& f = summary["finish"];
    std::fprintf(stderr,
                 "voxcam: relief: %s %dx%d px, %.4g x %.4g mm: %zu finish passes, %zu of %zu CL "
                 "points kept, %.2f s -> %s\n",
                 summary["mode"].get<std::string>().c_str(), summary["image"]["cols"].get<int>(),
                 summary["image"]["rows"].get<int>(), summary["size_mm"][0].get<double>(),
                 summary["size_mm"][1].get<double>(), f["passes"].get<size_t>(),
                 f["points"].get<size_t>(), f["dense_points"].get<size_t>(),
                 summary["timing_s"]["total"].get<double>(), j.outPath.c_str());
  }
  return 0;
}

}  // namespace

void registerRelief(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<ReliefCliOptions>();
  relief::ReliefJobOptions& j = o->job;
  auto* cmd = app.add_subcommand(
      "relief", "Cut an image as a relief: white stays at the surface, black is cut to --depth");
  cmd->add_option("--image", j.imagePath,
                  "Image: BMP (1/4/8/24/32-bit), PNG (8/16-bit), JPEG, TIFF")
      ->required();
  cmd->add_option("--width", j.width, "Relief width along X, mm")
      ->required()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--height", o->height, "Relief height, mm (default: width * rows / cols)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--depth", j.depth, "Depth of black, mm")->required()->check(CLI::PositiveNumber);
  cmd->add_option("--tool", j.tool, "Finishing TOOL (e.g. ball:1, flat:2, vee:6:60)")->required();
  auto* stepover = cmd->add_option("--stepover", j.stepover,
                                   "Stepover between passes, mm (arc length on a cylinder)")
                       ->check(CLI::PositiveNumber);
  cmd->add_option("--scallop", o->scallop, "Target scallop height instead of --stepover, mm")
      ->check(CLI::PositiveNumber)
      ->excludes(stepover);
  auto* cyl = cmd->add_option("--cylinder-radius", o->cylinderRadius,
                              "Wrap on a cylinder of this radius around X (4-axis, A), mm")
                  ->check(CLI::PositiveNumber);
  cmd->add_option("--smooth", j.smooth,
                  "Image smoothing: paper | gauss:SIGMA[mm] | median:K | none (default paper)")
      ->check([](const std::string& s) -> std::string {
        if (s == "paper" || s == "none" || s.rfind("gauss:", 0) == 0 || s.rfind("median:", 0) == 0)
          return {};
        return "expected paper, gauss:SIGMA, median:K or none";
      });
  cmd->add_option("--wrap", j.wrap,
                  "Cylindrical wrap: exact (gouge-free, default) | paper (A = y/R, Z = R + height)")
      ->needs(cyl)
      ->check(CLI::IsMember({"paper", "exact"}));
  cmd->add_flag("--invert", j.invert, "Swap black and white");
  cmd->add_option("--gamma", j.gamma, "Depth = depth * darkness^gamma (default 1)")
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--full-wrap", j.fullWrap, "Scale the image height to the full circumference")
      ->needs(cyl);
  cmd->add_option("--arch", j.arch,
                  "Elliptic arch base surface: ellipse:a,b[,stepDeg] (paper eq. 1)");
  cmd->add_option("--direction", j.direction,
                  "Passes along u (X, default) or v (image rows: Y or around A)")
      ->check(CLI::IsMember({"u", "v"}));
  auto* rough = cmd->add_option("--rough", j.roughTool,
                                "Roughing TOOL (z-level / radial levels before finishing)");
  cmd->add_option("--stepdown", j.stepdown, "Roughing stepdown, mm")
      ->needs(rough)
      ->check(CLI::PositiveNumber);
  cmd->add_option("--allowance", j.allowance, "Stock left by roughing along the tool axis, mm")
      ->needs(rough)
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--rough-stepover", j.roughStepover,
                  "Roughing stepover, mm (default 40 % of its D)")
      ->needs(rough)
      ->check(CLI::PositiveNumber);
  cmd->add_option("--chord-tol", j.chordTol,
                  "Chord deviation tolerance along a pass, mm (default 0.005)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--grid", j.gridSpacing,
                  "Fine grid spacing for the inverse offset, mm (default: pixel size)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--surface-grid", j.surfaceGrid,
                  "B-spline control grid NUxNV (default: one per pixel)");
  cmd->add_option("--safe-z", j.safeZ,
                  "Rapid height above the top surface / cylinder radius, mm (default 5)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--feed", j.feed, "Cutting feed, mm/min (default 1000)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--plunge-feed", j.plungeFeed, "Plunge feed, mm/min (default 300)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--spindle", j.rpm, "Spindle speed, rpm (default 12000)")
      ->check(CLI::PositiveNumber);
  cmd->add_flag(
      "--inverse-time", j.inverseTime,
      "G93 inverse-time feeds for moves that turn A (always for --direction v on a cylinder; "
      "otherwise G94, A-only moves in deg/min at the tip's radius)");
  cmd->add_option("--post", j.post, "Post: linuxcnc, grbl, fanuc (default linuxcnc)")
      ->check(CLI::IsMember({"linuxcnc", "grbl", "fanuc"}));
  cmd->add_option("--part-out", j.partOut, "Also write the target relief solid as STL");
  cmd->add_option("--base", j.baseThickness,
                  "Flat part: block thickness below the deepest point, mm (default 2)")
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--summary", o->summaryJson,
                "Print a JSON summary (sizes, points, timings) on stdout");
  cmd->add_option("-o,--output", j.outPath, "Output G-code file")->required();
  ctx.on(cmd, [o, &ctx] {
    return withOutputs({{o->job.outPath, false, "-o"}, {o->job.partOut, false, "--part-out"}},
                       [&] { return runRelief(*o, ctx); });
  });
}

}  // namespace voxcam::cli
