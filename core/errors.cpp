#include "core/errors.h"

#include <csignal>
#include <cstdio>

#include "core/progress.h"

namespace voxcam {

std::string SourceLocation::str() const {
  if (file.empty()) return {};
  std::string s = file;
  // Appended piecewise: GCC 12's -Wrestrict misfires on `":" + std::to_string(n)` (PR 105329).
  if (line > 0) {
    s += ':';
    s += std::to_string(line);
    if (col > 0) {
      s += ':';
      s += std::to_string(col);
    }
  }
  return s;
}

std::string Error::line() const {
  std::string s = "voxcam: error: ";
  s += what();
  if (!where_.empty()) s += " (" + where_ + ")";
  // One line, always: messages from libraries (assimp, nlohmann) may carry line breaks.
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  return s;
}

namespace {

std::string cancelMessage(int signal) {
  switch (signal) {
    case SIGTERM:
      return "interrupted (SIGTERM)";
    case SIGHUP:
      return "interrupted (SIGHUP)";
    default:
      return "interrupted";
  }
}

}  // namespace

CancelledError::CancelledError() : CancelledError(cancelSignal()) {}

CancelledError::CancelledError(int signal)
    : Error(cancelMessage(signal > 0 ? signal : SIGINT)), signal_(signal > 0 ? signal : SIGINT) {}

std::string formatBytes(double bytes) {
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB", "PiB"};
  int u = 0;
  while (bytes >= 1024.0 && u < 5) {
    bytes /= 1024.0;
    ++u;
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, u == 0 ? "%.0f %s" : "%.2f %s", bytes, units[u]);
  return buf;
}

}  // namespace voxcam
