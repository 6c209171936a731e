// voxcam report DIR: the self-contained report.html of a verify/run result (issue 8).
#include "tools/cli/cli.h"

namespace voxcam::cli {

namespace {

struct ReportOptions {
  std::string dir, out;
};

int runReport(const ReportOptions& opts, Context& ctx) {
  (void)opts;
  (void)ctx;
  notImplemented("report", 8);
}

}  // namespace

void registerReport(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<ReportOptions>();
  auto* cmd = app.add_subcommand("report", "Write report.html (images embedded) for a result");
  cmd->add_option("DIR", o->dir, "Result directory with metrics.json and images")->required();
  cmd->add_option("-o,--output", o->out, "Output HTML file (default DIR/report.html)");
  ctx.on(cmd, [o, &ctx] { return runReport(*o, ctx); });
}

}  // namespace voxcam::cli
