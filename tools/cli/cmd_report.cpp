// voxcam report --dir DIR [--views iso,top,front] [--size WxH]: the images and the self-contained
// report.html of a verify/run result (issue 8, render/report_job.h).
#include <cstdio>

#include "core/errors.h"
#include "tools/cli/render_api.h"
#include "tools/cli/cli.h"

namespace voxcam::cli {

namespace {

struct ReportOptions {
  std::string dir, dirOption, out, size = "1280x960";
  std::vector<std::string> views{"iso", "top", "front"};
  int closeups = 3;
};

int runReport(const ReportOptions& opts, Context& ctx) {
  if (!opts.dir.empty() && !opts.dirOption.empty() && opts.dir != opts.dirOption)
    throw UsageError("two result directories given (DIR and --dir)", "--dir");
  render::ReportJobOptions job;
  job.dir = opts.dirOption.empty() ? opts.dir : opts.dirOption;
  if (job.dir.empty()) throw UsageError("no result directory: give --dir DIR", "--dir");
  job.views = opts.views;
  const auto [w, h] = renderApi().parseSize(opts.size);
  job.width = w;
  job.height = h;
  job.closeups = opts.closeups;
  job.output = opts.out;
  job.progress = !ctx.quiet;
  const auto files = renderApi().runReportJob(job);
  if (!ctx.quiet && !files.empty()) std::printf("%s\n", files.back().c_str());
  return 0;
}

}  // namespace

void registerReport(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<ReportOptions>();
  auto* cmd = app.add_subcommand(
      "report",
      "Render the views, toolpath, worst-gouge close-ups (and the developed map of cylinder "
      "blanks) of a verify/run result and write report.html with the images embedded");
  cmd->add_option("DIR", o->dir, "Result directory with metrics.json and stock.vxs (or --dir)");
  cmd->add_option("--dir", o->dirOption, "Result directory (same as DIR)");
  cmd->add_option("--views", o->views,
                  "Views, comma separated: iso, top, front, right, left, back, bottom, AZ:EL "
                  "(default iso,top,front)")
      ->delimiter(',')
      ->expected(1)
      ->take_all();
  cmd->add_option("--size", o->size, "Image size WxH in pixels (default 1280x960)");
  cmd->add_option("--closeups", o->closeups, "Close-ups of the worst gouges (default 3)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("-o,--output", o->out, "Output HTML file (default DIR/report.html)");
  ctx.on(cmd, [o, &ctx] {
    return withOutputs({{o->out, false, "-o"}}, [&] { return runReport(*o, ctx); });
  });
}

}  // namespace voxcam::cli
