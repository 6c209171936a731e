#pragma once
// voxcam's typed errors. Library code throws; the CLI catches once and maps to the exit codes of
// INTERFACES.md (2 bad input/usage/refused resources, 3 internal) and prints
// `voxcam: error: <what> (<where>)`.
#include <stdexcept>
#include <string>

namespace voxcam {

// Where an input error is: a file with optional line and column, or a JSON key path.
struct SourceLocation {
  std::string file;  // file path or key path ("operations[1].tool")
  int line = 0;      // 1-based, 0 = unknown
  int col = 0;       // 1-based, 0 = unknown
  std::string str() const;  // "file:line:col", omitting unknown parts
};

class Error : public std::runtime_error {
 public:
  Error(std::string what, std::string where = {})
      : std::runtime_error(what), where_(std::move(where)) {}
  const std::string& where() const { return where_; }
  virtual int exitCode() const { return 3; }
  // The one-line form of INTERFACES.md: "voxcam: error: <what> (<where>)".
  std::string line() const;

 private:
  std::string where_;
};

// Bad input data (file contents, strings, values): exit code 2.
class InputError : public Error {
 public:
  InputError(std::string what, const SourceLocation& loc = {})
      : Error(std::move(what), loc.str()), loc_(loc) {}
  InputError(std::string what, std::string where) : Error(std::move(what), std::move(where)) {}
  const SourceLocation& location() const { return loc_; }
  int exitCode() const override { return 2; }

 private:
  SourceLocation loc_;
};

// Bad command-line usage: exit code 2.
class UsageError : public Error {
 public:
  using Error::Error;
  int exitCode() const override { return 2; }
};

// A request refused because it would exceed a resource (memory): exit 2, says what it needs.
class ResourceError : public Error {
 public:
  using Error::Error;
  int exitCode() const override { return 2; }
};

// A feature that exists in the contract but is not built yet: exit 2.
class NotImplementedError : public Error {
 public:
  using Error::Error;
  int exitCode() const override { return 2; }
};

// Long work stopped through the progress interrupter: by the user (Ctrl-C, SIGINT) or by a job
// runner (SIGTERM from `timeout`, CI runners and Slurm's scancel; SIGHUP). The exit code is the
// shell's 128 + signal (130 for Ctrl-C, 143 for SIGTERM), so a runner still sees which signal
// stopped the command, but only after the command removed its unfinished outputs.
class CancelledError : public Error {
 public:
  CancelledError();  // the signal that requested cancellation (progress.h), SIGINT when none
  explicit CancelledError(int signal);
  int signal() const { return signal_; }
  int exitCode() const override { return 128 + signal_; }

 private:
  int signal_;
};

// Broken invariant: a bug in voxcam, exit code 3.
class InternalError : public Error {
 public:
  using Error::Error;
  int exitCode() const override { return 3; }
};

// Formats a byte count for messages: "1.50 GiB".
std::string formatBytes(double bytes);

}  // namespace voxcam
