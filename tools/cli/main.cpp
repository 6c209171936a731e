// voxcam CLI entry point: parses, applies the global options, runs the chosen subcommand, and maps
// every error to one line on stderr and the exit codes of INTERFACES.md (caught once, here):
//   0 ok/pass, 1 verdict fail, 2 bad input or usage (CLI11 parse errors too), 3 internal error,
//   128 + signal when interrupted (130 Ctrl-C, 143 SIGTERM, 129 SIGHUP), outputs cleaned up.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <regex>
#include <string>
#include <thread>

#include "core/errors.h"
#include "core/file_io.h"
#include "core/memory.h"
#include "core/progress.h"
#include "planner/relief/module_load.h"
#include "tools/cli/cli.h"

namespace voxcam::cli {

Backend Context::resolvedBackend() const { return resolveBackend(parseBackend(backend)); }

void notImplemented(const std::string& name, int issue) {
  throw NotImplementedError("'" + name + "' is not implemented yet (issue " +
                            std::to_string(issue) + ")");
}

namespace {

std::string versionString() {
  std::string s = "voxcam " VOXCAM_VERSION;
  s += cudaBuilt() ? " (CUDA built, sm_90; CPU fallback without a GPU)" : " (CPU only, no CUDA)";
  return s;
}

void applyGlobals(const Context& ctx) {
  if (ctx.quiet || ctx.progress == "none")
    setProgressMode(ProgressMode::Quiet);
  else if (ctx.progress == "bar")
    setProgressMode(ProgressMode::Bar);
  else if (ctx.progress == "lines")
    setProgressMode(ProgressMode::Lines);
  else
    setProgressMode(ProgressMode::Auto);
  if (!ctx.maxMemory.empty()) setMemoryBudget(parseByteSize(ctx.maxMemory));
  parseBackend(ctx.backend);  // validates early; resolution waits until a command needs it
}

// One line: CLI11 messages may span lines.
std::string oneLine(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

// CLI11's PositiveNumber / NonNegativeNumber checks print DBL_MAX in full ("Value abc not in range
// 0.000000 to 1797…368.000000"), even for text that is no number: say what is wrong instead.
std::string plainRange(const std::string& what) {
  static const std::regex re("Value (.*) not in range -?[0-9.]+ to 1797[0-9]{100,}\\.0+");
  std::smatch m;
  if (!std::regex_search(what, m, re)) return what;
  const std::string v = m[1];
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  std::string plain;
  if (v.empty() || end != v.c_str() + v.size())
    plain = "'" + v + "' is not a number";
  else if (!std::isfinite(d))
    plain = v + " is not a finite number";
  else if (d < 0)
    plain = v + " must not be negative";
  else if (d == 0)
    plain = v + " must be positive";
  else
    plain = v + " is out of range";
  return std::string(m.prefix()) + plain + std::string(m.suffix());
}

// A CLI11 parse error as our one-line UsageError, naming the command whose --help applies.
UsageError usageErrorOf(const CLI::App& app, const CLI::ParseError& e) {
  const CLI::App* leaf = &app;
  std::string path = "voxcam";
  while (!leaf->get_subcommands().empty()) {
    leaf = leaf->get_subcommands().front();
    path += " " + leaf->get_name();
  }
  std::string what = plainRange(oneLine(e.what()));
  // "voxcam frob", "voxcam simulate --frob": CLI11 reports a missing requirement first, but the
  // unknown word is the real problem.
  const auto rest = app.remaining(true);
  // "The following argument was not expected: --frob": an unknown option, said as such.
  if (const auto* x = dynamic_cast<const CLI::ExtrasError*>(&e)) {
    (void)x;
    static const std::regex extra("not expected: (\\S+)");
    std::smatch m;
    if (std::regex_search(what, m, extra)) {
      const std::string word = m[1];
      what = word.rfind("-", 0) == 0 ? "unknown option '" + word + "'"
                                     : "unexpected argument '" + word + "'";
    }
  }
  if (!rest.empty() && dynamic_cast<const CLI::RequiredError*>(&e)) {
    if (rest.front().rfind("-", 0) == 0)
      what = "unknown option '" + rest.front() + "'";
    else if (leaf->get_require_subcommand_min() > 0)
      what = "unknown command '" + rest.front() + "'";
    else
      what = "unexpected argument '" + rest.front() + "'";
  }
  return UsageError(what, "see '" + path + " --help'");
}

int run(int argc, char** argv) {
  // Library code reads no environment (options only): the module folder override comes in here.
  if (const char* d = std::getenv("VOXCAM_MODULE_DIR"); d && *d) setModuleDir(d);
  CLI::App app{"voxcam: CAM verification. Plans toolpaths on voxel models, replays G-code on a "
               "voxel blank, and measures gouge, scallop and residual stock against the part.",
               "voxcam"};
  Context ctx;
  app.set_version_flag("--version", versionString(), "Print the version (and whether CUDA was built)");
  app.fallthrough();  // global options may follow the subcommand
  app.require_subcommand(1);
  app.add_flag("-q,--quiet", ctx.quiet, "No progress output and no notices");
  app.add_option("--progress", ctx.progress, "Progress display: auto (bar on a terminal, lines "
                 "otherwise), bar, lines, none")
      ->check(CLI::IsMember({"auto", "bar", "lines", "none"}));
  app.add_option("--max-memory", ctx.maxMemory,
                 "Memory budget, e.g. 4G, 512M, 1.5GiB (default: 60 % of physical RAM)");
  app.add_option("--backend", ctx.backend, "Compute backend: auto, cpu, cuda")
      ->check(CLI::IsMember({"auto", "cpu", "cuda"}));
  app.footer("Exit codes: 0 ok/pass, 1 verdict fail, 2 bad input or usage, 3 internal error.\n"
             "Run 'voxcam COMMAND --help' for a command's options.");

  registerGcode(app, ctx);
  registerPlan(app, ctx);
  registerRelief(app, ctx);
  registerSimulate(app, ctx);
  registerVerify(app, ctx);
  registerRun(app, ctx);
  registerRender(app, ctx);
  registerReport(app, ctx);
  registerMesh(app, ctx);
  registerTool(app, ctx);
  registerSweep(app, ctx);
  registerOptimize(app, ctx);

  try {
    try {
      app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
      throw usageErrorOf(app, e);
    }
    applyGlobals(ctx);
    installInterruptHandler();
    const CLI::App* leaf = &app;
    while (!leaf->get_subcommands().empty()) leaf = leaf->get_subcommands().front();
    auto it = ctx.actions.find(leaf);
    if (it == ctx.actions.end())
      throw UsageError("'" + leaf->get_name() + "' needs a subcommand",
                       "see voxcam " + leaf->get_name() + " --help");
    const int rc = it->second();
    // Everything a command printed (moves with --jsonl -, verdict lines, summaries) reached
    // stdout: a full disk or /dev/full is an error (exit 2), not a silent exit 0.
    flushStdout();
    return rc;
  } catch (const Error& e) {
    std::fprintf(stderr, "%s\n", e.line().c_str());
    return e.exitCode();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "voxcam: error: internal: %s\n", oneLine(e.what()).c_str());
    return 3;
  } catch (...) {
    std::fprintf(stderr, "voxcam: error: internal: unknown exception\n");
    return 3;
  }
}

}  // namespace
}  // namespace voxcam::cli

namespace {

// OpenMP threads that wait at a barrier spin (libgomp's default) and take the core from the
// thread they wait for when the machine has more runnable threads than cores: on this project's
// 2-core machine with other builds beside it, `voxcam run` on the compound scene took 26-31 s
// (simulate 15-18 s, 19-21 s of CPU) against 12-16 s (simulate 3-4 s, 10 s of CPU) with
// OMP_WAIT_POLICY=passive (issue 24). libgomp reads the variable when it loads, before main, so a
// small machine (<= 4 hardware threads) re-runs itself with it once, unless the user set it or
// GOMP_SPINCOUNT. Larger hosts keep the spin (unmeasured there; their regions are shorter).
void passiveWaitOnSmallMachines(char** argv) {
#if defined(__linux__)
  if (std::getenv("OMP_WAIT_POLICY") || std::getenv("GOMP_SPINCOUNT")) return;
  const unsigned n = std::thread::hardware_concurrency();
  if (n == 0 || n > 4) return;
  if (setenv("OMP_WAIT_POLICY", "passive", 1) != 0) return;
  execv("/proc/self/exe", argv);  // returns only on failure: then go on spinning
  unsetenv("OMP_WAIT_POLICY");
#else
  (void)argv;
#endif
}

}  // namespace

int main(int argc, char** argv) {
  passiveWaitOnSmallMachines(argv);
  return voxcam::cli::run(argc, argv);
}
