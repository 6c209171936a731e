#pragma once
// Running other programs (sbatch, squeue, scancel, sacct) and capturing what they say.
#include <string>
#include <vector>

namespace voxcam::sweep {

struct ProcessResult {
  int code = -1;  // exit status; 128 + signal when killed; 127 when it could not be started
  std::string out, err;
};

// Runs argv[0] (looked up on PATH) with the rest as its arguments, stdin from /dev/null, and
// waits for it. Never throws for the program's own failure: see `code`.
ProcessResult runProcess(const std::vector<std::string>& argv);
// Whether `name` is an executable on PATH.
bool onPath(const std::string& name);
// This executable's absolute path (/proc/self/exe).
std::string selfExe();

}  // namespace voxcam::sweep
