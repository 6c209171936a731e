#pragma once
// The layout of a sweep's output folder DIR, shared by the engines, the tasks and collect:
//   sweep.json        the resolved sweep (sweep_spec.h), written once before anything runs
//   engine.json       the engine of the last run and every Slurm submission (slurm_engine.h)
//   variants/K/       a finished variant: metrics.json, junit.xml, the program, report, task.json;
//                     written as variants/.K.tmp-HOST-PID and renamed when complete
//   logs/K.err        the task's stderr; logs/K.exit its exit status ("0", "2", "signal 9"),
//                     written by whoever ran the task (the local pool, the Slurm task script)
//   results.csv, results.json, report.html, best.json, best.ngc   collect's outputs
#include <optional>
#include <string>

#include "tools/sweep/sweep_spec.h"

namespace voxcam::sweep {

struct SweepDir {
  std::string root;
  std::string file(const std::string& name) const;  // DIR/name
  std::string variant(size_t k) const;              // DIR/variants/K
  std::string errLog(size_t k) const;               // DIR/logs/K.err
  std::string exitFile(size_t k) const;             // DIR/logs/K.exit
};

// Writes DIR/sweep.json (and variants/, logs/). Throws UsageError when DIR already holds a sweep
// (resume it, or choose another --out).
SweepDir createSweepDir(const Sweep& s, const std::string& dir);
// Opens a sweep folder. Throws InputError when DIR/sweep.json is absent or damaged.
Sweep openSweepDir(const std::string& dir);

// What a variant's files say about it.
struct VariantFiles {
  enum State { Done, Failed, Missing };
  State state = Missing;
  // The recorded status (128 + signal for a signal); a task stopped from outside (SIGTERM,
  // SIGKILL, SIGHUP, exit 130) is Missing, any other status Failed.
  std::optional<int> exitCode;
  std::string reason;  // Failed/Missing: how it ended and the last line of its stderr, if any
};
VariantFiles scanVariant(const SweepDir& d, size_t k);
// Forgets a failed or missing variant's exit status and temporaries before it runs again.
void clearVariantAttempt(const SweepDir& d, size_t k);

// Writes `text` to `path` through a temporary in the same folder and a rename.
void writeTextAtomic(const std::string& path, const std::string& text);
std::string readText(const std::string& path);  // "" when unreadable
// Last non-empty line of a text file (at most `maxLen` characters), "" when none.
std::string lastLine(const std::string& path, size_t maxLen = 240);
std::string hostName();

}  // namespace voxcam::sweep
