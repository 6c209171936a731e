#pragma once
// Runs the built `voxcam` binary (VOXCAM_EXE, defined for tests/tools) with `args`: stdout to
// /dev/null, stderr into *err when given (else dropped). Returns the exit status, -1 when the
// process did not exit normally. `quiet` adds --quiet (no progress lines on stderr).
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "tests/common/files.h"

namespace voxcam::tests {

inline int runVoxcam(const std::string& args, std::string* err = nullptr, bool quiet = true) {
  static std::atomic<int> counter{0};
  std::string e = (std::filesystem::temp_directory_path() / "voxcam_cli_").string();
  e += std::to_string(::getpid());
  e += '_';
  e += std::to_string(counter++);
  e += ".err";
  std::string cmd = VOXCAM_EXE;
  if (quiet) cmd += " --quiet";
  cmd += ' ';
  cmd += args;
  cmd += " >/dev/null 2>";
  cmd += err ? e : std::string("/dev/null");
  const int st = std::system(cmd.c_str());
  if (err) {
    *err = slurp(e);
    std::filesystem::remove(e);
  }
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

}  // namespace voxcam::tests
