// voxcam sweep SWEEP.json --out DIR [--engine local|slurm] [--jobs N] [--slurm-opt '...']: many
// variants of a scene planned and verified, the best program kept (tools/sweep/); and its
// subcommands task, status, collect and resume. Exit 0 when every variant finished and one
// passes, 1 when none passes or some are failed or missing, 2 bad input (nothing run).
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>

#include "core/errors.h"
#include "core/progress.h"
#include "tools/cli/cli.h"
#include "tools/cli/run_job.h"
#include "tools/sweep/collect.h"
#include "tools/sweep/local_engine.h"
#include "tools/sweep/process.h"
#include "tools/sweep/slurm_engine.h"
#include "tools/sweep/sweep_status.h"
#include "tools/sweep/task.h"

namespace fs = std::filesystem;

namespace voxcam::cli {

namespace {

struct SweepCmdOptions {
  std::string sweep, out, engine, slurmOpt, dir;
  int jobs = 0;
  long long variant = -1;
  bool wait = false, noRender = false, json = false;
};

std::vector<std::string> taskGlobals(const Context& ctx) {
  if (ctx.backend == "auto") return {};
  return {"--backend", ctx.backend};
}

int summarize(const sweep::Results& r, const sweep::Sweep& s, const std::string& dir,
              const Context& ctx, const std::string& how) {
  if (!ctx.quiet) {
    std::printf("sweep %s: %zu variants: %zu pass, %zu fail, %zu failed, %zu missing%s\n",
                s.name.c_str(), r.rows.size(), r.pass, r.fail, r.failed.size(), r.missing.size(),
                how.c_str());
    std::printf("  %s %s\n", r.best ? "best" : "no best:", r.why.c_str());
    auto list = [](const std::vector<size_t>& v) {
      std::string o;
      for (size_t k : v) o += (o.empty() ? "" : ", ") + std::to_string(k);
      return o;
    };
    if (!r.failed.empty()) std::printf("  failed  %s (logs/K.err)\n", list(r.failed).c_str());
    if (!r.missing.empty()) std::printf("  missing %s\n", list(r.missing).c_str());
    if (!r.failed.empty() || !r.missing.empty())
      std::printf("  'voxcam sweep resume %s' runs only those\n", dir.c_str());
    std::printf("  results %s/results.csv, results.json, report.html\n", dir.c_str());
    if (r.best) std::printf("  best    %s/best.ngc, best.json\n", dir.c_str());
  }
  return r.best && r.failed.empty() && r.missing.empty() ? 0 : 1;
}

// Runs (local) or submits (slurm) the listed variants of the sweep in d.
int execute(const sweep::SweepDir& d, const sweep::Sweep& s, const std::vector<size_t>& todo,
            const SweepCmdOptions& o, const std::string& engine, const Context& ctx) {
  const std::string exe = sweep::selfExe();
  if (engine == "slurm") {
    sweep::SlurmSubmit sub;
    sub.exe = exe;
    sub.globalArgs = taskGlobals(ctx);
    sub.extra = sweep::splitWords(o.slurmOpt);
    const sweep::Submission j = sweep::submitSlurm(s, d, todo, sub);
    if (!ctx.quiet)
      std::printf(
          "sweep %s: %zu variants submitted as Slurm array job %s (--array=%s), collect "
          "job %s after it\n  'voxcam sweep status %s' follows it\n",
          s.name.c_str(), todo.size(), j.arrayJob.c_str(),
          sweep::arraySpec(todo, s.slurm.maxParallel).c_str(), j.collectJob.c_str(),
          d.root.c_str());
    if (!o.wait) return 0;
    sweep::waitForJobs({j.arrayJob, j.collectJob});
    return summarize(sweep::collectSweep(d.root), s, d.root, ctx, " (slurm)");
  }
  sweep::recordEngine(d, "local", nullptr);
  sweep::LocalOptions lo;
  lo.exe = exe;
  lo.globalArgs = taskGlobals(ctx);
  lo.jobs = o.jobs;
  lo.useGpus = ctx.backend != "cpu";
  lo.quiet = ctx.quiet;
  const auto t0 = std::chrono::steady_clock::now();
  const sweep::LocalSummary ls = sweep::runLocal(d, todo, lo);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  char how[96];
  std::snprintf(how, sizeof how, " (local, %d workers, %.1f s)", ls.workers, wall);
  return summarize(sweep::collectSweep(d.root), s, d.root, ctx, how);
}

int sweepCmd(const SweepCmdOptions& o, const Context& ctx) {
  if (o.sweep.empty())
    throw UsageError("missing SWEEP.json (or one of: task, status, collect, resume)",
                     "see 'voxcam sweep --help'");
  if (o.out.empty()) throw UsageError("--out DIR is required", "voxcam sweep");
  const std::string engine = o.engine.empty() ? "local" : o.engine;
  if (engine == "slurm" && !sweep::onPath("sbatch"))
    throw UsageError(
        "sbatch is not on PATH (--engine slurm needs Slurm's client tools; "
        "tools/slurm-local start runs a one-node cluster here)",
        "--engine slurm");
  (void)sweep::splitWords(o.slurmOpt);  // a bad --slurm-opt is refused before anything is written
  sweep::Sweep s = sweep::loadSweep(o.sweep);
  if (o.noRender) s.render = false;
  const sweep::SweepDir d = sweep::createSweepDir(s, o.out);
  std::vector<size_t> all(s.variants.size());
  for (size_t k = 0; k < all.size(); ++k) all[k] = k;
  return execute(d, s, all, o, engine, ctx);
}

int resumeCmd(const SweepCmdOptions& o, const Context& ctx) {
  const sweep::Sweep s = sweep::openSweepDir(o.dir);
  const sweep::SweepDir d{fs::absolute(o.dir).lexically_normal().string()};
  const sweep::SweepStatus st = sweep::sweepStatus(d, s);
  const std::vector<size_t> todo = sweep::variantsToResume(st);
  if (todo.empty()) {
    if (!ctx.quiet) {
      if (st.activeJobs.empty())
        std::printf("sweep %s: nothing to resume, every variant has its result\n", s.name.c_str());
      else
        std::printf(
            "sweep %s: nothing to resume; the rest is still queued or running (Slurm job "
            "%s)\n",
            s.name.c_str(), st.activeJobs.front().c_str());
    }
    return summarize(sweep::collectSweep(d.root), s, d.root, ctx, "");
  }
  for (size_t k : todo) sweep::clearVariantAttempt(d, k);
  const std::string engine =
      !o.engine.empty() ? o.engine : (st.engine.empty() ? "local" : st.engine);
  return execute(d, s, todo, o, engine, ctx);
}

sweep::TaskOutput runVariant(const scene::Scene& sc, const std::string& outDir, bool render,
                             const Context& ctx) {
  scene::Scene s = sc;
  s.render = render;
  scene::RunOptions ro;
  ro.outDir = outDir;
  ro.backend = ctx.backend == "auto" ? "" : ctx.backend;
  ro.render = render;
  ro.progress = !ctx.quiet;
  const scene::RunResult r = scene::runScene(s, ro);
  return {r.metrics, r.gcodePath, r.reportPath};
}

}  // namespace

void registerSweep(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<SweepCmdOptions>();
  auto* cmd = app.add_subcommand(
      "sweep",
      "Plan and verify many variants of a scene (a grid, a list, or G-code programs), "
      "keep the best; on a local pool or a Slurm cluster");
  cmd->fallthrough();
  cmd->add_option("SWEEP", o->sweep, "Sweep file (JSON, see README 'Sweeps')");
  cmd->add_option("--out", o->out, "Output folder (results.csv, report.html, best.ngc, variants/)");
  auto engineOpt = [&](CLI::App* c) {
    c->add_option("--engine", o->engine,
                  "local (default: worker processes here) or slurm "
                  "(one sbatch array + a collect job)")
        ->check(CLI::IsMember({"local", "slurm"}));
    c->add_option("--jobs", o->jobs, "Local workers (default: one per core, or per GPU)")
        ->check(CLI::PositiveNumber);
    c->add_option("--slurm-opt", o->slurmOpt,
                  "More sbatch options for the array, e.g. "
                  "'--partition=gpu --qos=long' (after the sweep file's \"slurm\")");
    c->add_flag("--wait", o->wait, "slurm: wait for the array and the collect job, then report");
  };
  engineOpt(cmd);
  cmd->add_flag("--no-render", o->noRender, "No images or report.html per variant");
  ctx.on(cmd, [o, &ctx] { return sweepCmd(*o, ctx); });

  auto* task = cmd->add_subcommand("task",
                                   "Run variant K of the sweep in DIR (what the engines "
                                   "launch; exit 0 once its result folder is complete)");
  task->add_option("DIR", o->dir, "Sweep folder")->required();
  task->add_option("K", o->variant, "Variant number (0-based)")->required();
  ctx.on(task, [o, &ctx] {
    // Slurm ends a cancelled or timed-out task with SIGTERM: stop as after Ctrl-C, removing the
    // temporary result folder.
    std::signal(SIGTERM, [](int) { requestCancel(); });
    sweep::runTask(o->dir, o->variant,
                   [&](const scene::Scene& sc, const std::string& out, bool render) {
                     return runVariant(sc, out, render, ctx);
                   });
    return 0;
  });

  auto* status = cmd->add_subcommand("status", "Each variant's state (files, squeue, sacct)");
  status->add_option("DIR", o->dir, "Sweep folder")->required();
  status->add_flag("--json", o->json, "One JSON object on stdout");
  ctx.on(status, [o, &ctx] {
    const sweep::Sweep s = sweep::openSweepDir(o->dir);
    const sweep::SweepDir d{fs::absolute(o->dir).lexically_normal().string()};
    const sweep::SweepStatus st = sweep::sweepStatus(d, s);
    if (o->json)
      std::printf("%s\n", sweep::statusJson(st).dump().c_str());
    else if (!ctx.quiet)
      std::printf("%s", sweep::statusText(st, s).c_str());
    return 0;
  });

  auto* collect = cmd->add_subcommand(
      "collect", "Write results.csv, results.json, report.html, best.json and best.ngc");
  collect->add_option("DIR", o->dir, "Sweep folder")->required();
  ctx.on(collect, [o, &ctx] {
    const sweep::Sweep s = sweep::openSweepDir(o->dir);
    return summarize(sweep::collectSweep(o->dir), s, o->dir, ctx, "");
  });

  auto* resume = cmd->add_subcommand("resume", "Run again only the failed and missing variants");
  resume->add_option("DIR", o->dir, "Sweep folder")->required();
  engineOpt(resume);
  ctx.on(resume, [o, &ctx] { return resumeCmd(*o, ctx); });
}

}  // namespace voxcam::cli
