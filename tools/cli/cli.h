#pragma once
// Shared pieces of the voxcam CLI. Each subcommand lives in cmd_<name>.cpp and registers itself
// with registerX(app, ctx): it adds its options and an action (Context::on). main parses, applies
// the global options, then runs the action of the subcommand that was chosen. Actions return the
// exit code (0 ok/pass, 1 verdict fail) and throw core/errors.h types for everything else.
#include <CLI/CLI.hpp>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

#include "core/errors.h"
#include "core/file_io.h"
#include "core/parallel.h"

namespace voxcam::simulator {
struct ProgramSetup;
}

namespace voxcam::cli {

struct Context {
  // Global options (before or after the subcommand).
  bool quiet = false;
  std::string progress = "auto";  // auto | bar | lines | none
  std::string maxMemory;          // empty: the default budget
  std::string backend = "auto";   // auto | cpu | cuda

  // Backend requested on the command line, resolved (prints the CPU-fallback notice once).
  Backend resolvedBackend() const;

  void on(const CLI::App* sub, std::function<int()> action) { actions[sub] = std::move(action); }
  std::map<const CLI::App*, std::function<int()>> actions;
};

// Ctrl-C leaves no partial outputs (issue 10): runs `action`; when it is interrupted
// (CancelledError), removes those of `outputs` (files or folders the command writes) that did not
// exist before it started, then rethrows. Single files are written to a temporary name and
// renamed, so this matters for commands with several outputs (relief -o + --part-out) and result
// folders (verify, run, render of several views). Outputs that existed before are left as they
// are; empty paths are ignored.
inline int removingOutputsOnCancel(const std::vector<std::string>& outputs,
                                   const std::function<int()>& action) {
  std::vector<std::filesystem::path> fresh;
  for (const auto& o : outputs) {
    std::error_code ec;
    if (!o.empty() && !std::filesystem::exists(std::filesystem::symlink_status(o, ec)))
      fresh.emplace_back(o);
  }
  try {
    return action();
  } catch (const CancelledError&) {
    for (const auto& p : fresh) {
      std::error_code ec;
      std::filesystem::remove_all(p, ec);
    }
    throw;
  }
}

// One output argument of a command: the path, whether it names a folder (else a file), and the
// option that names it in messages ("--out").
struct OutputArg {
  std::string path;
  bool folder = false;
  std::string option;
};

// Checks every output before any work is done (core/file_io.h: a folder where a file goes, a
// file where a folder goes, a missing folder: InputError, exit 2), then runs `action` under
// removingOutputsOnCancel. Empty paths (optional outputs not given) are skipped.
inline int withOutputs(const std::vector<OutputArg>& outs, const std::function<int()>& action) {
  std::vector<std::string> paths;
  for (const OutputArg& o : outs) {
    if (o.path.empty()) continue;
    if (o.folder)
      checkOutputDirPath(o.path, o.option);
    else
      checkOutputFilePath(o.path, o.option);
    paths.push_back(o.path);
  }
  return removingOutputsOnCancel(paths, action);
}

// The collision options of simulate and verify (issue 20; simulator/job_common.h CollisionSetup).
struct CollideArgs {
  std::string toolLibrary;
  std::vector<std::string> fixtures;
  double holderClearance = -1;  // < 0: not given
  bool rapidDogleg = false;
};

inline void addCollideOptions(CLI::App* cmd, CollideArgs& a) {
  cmd->add_option("--tool-library", a.toolLibrary,
                  "Tools with holders by number: a Fusion 360 tool library JSON export or a "
                  "CAMotics tool table (--tool wins for the numbers it gives)");
  cmd->add_option("--fixture", a.fixtures,
                  "A fixture the tool must not touch (vise jaw, clamp): box:x0,y0,z0,x1,y1,z1 or "
                  "a mesh path; repeatable")
      ->allow_extra_args(false);
  cmd->add_option("--holder-clearance", a.holderClearance,
                  "Smallest allowed distance (mm) from the holder to the stock and fixtures: a "
                  "finding below it (and a failed check in verify)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--rapid-dogleg", a.rapidDogleg,
                "Rapids move Z up first, then XY, then Z down (the machine's rapid path; "
                "default: straight, as LinuxCNC)");
}

// What the program runs on (issue 21; simulator/job_common.h ProgramSetup): --tool-table,
// --machine, --subroutine-path of simulate and verify (program_args.cpp).
struct ProgramArgs {
  std::string toolTable, machine;
  std::vector<std::string> subroutinePath;
};
void addProgramOptions(CLI::App* cmd, ProgramArgs& a);
// Reads the machine profile (InputError naming its file and key).
simulator::ProgramSetup programSetup(const ProgramArgs& a);

// Throws NotImplementedError "'<name>' is not implemented yet (issue N)".
[[noreturn]] void notImplemented(const std::string& name, int issue);

// One per cmd_<name>.cpp.
void registerGcode(CLI::App& app, Context& ctx);
void registerPlan(CLI::App& app, Context& ctx);
void registerRelief(CLI::App& app, Context& ctx);
void registerSimulate(CLI::App& app, Context& ctx);
void registerVerify(CLI::App& app, Context& ctx);
void registerRun(CLI::App& app, Context& ctx);
void registerRender(CLI::App& app, Context& ctx);
void registerReport(CLI::App& app, Context& ctx);
void registerMesh(CLI::App& app, Context& ctx);
void registerTool(CLI::App& app, Context& ctx);
void registerSweep(CLI::App& app, Context& ctx);
void registerOptimize(CLI::App& app, Context& ctx);

}  // namespace voxcam::cli
