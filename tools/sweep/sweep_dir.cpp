#include "tools/sweep/sweep_dir.h"

#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/errors.h"
#include "core/file_io.h"
#include "tools/scene/json_reader.h"

namespace fs = std::filesystem;

namespace voxcam::sweep {

std::string SweepDir::file(const std::string& name) const {
  return (fs::path(root) / name).string();
}
std::string SweepDir::variant(size_t k) const {
  return (fs::path(root) / "variants" / std::to_string(k)).string();
}
std::string SweepDir::errLog(size_t k) const {
  return (fs::path(root) / "logs" / (std::to_string(k) + ".err")).string();
}
std::string SweepDir::exitFile(size_t k) const {
  return (fs::path(root) / "logs" / (std::to_string(k) + ".exit")).string();
}

void writeTextAtomic(const std::string& path, const std::string& text) {
  writeFileAtomic(path, text.data(), text.size(), "sweep file");
}

std::string readText(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return {};
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::string lastLine(const std::string& path, size_t maxLen) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return {};
  // Only the tail: a runaway stderr must not be read whole.
  f.seekg(0, std::ios::end);
  const auto size = static_cast<long long>(f.tellg());
  f.seekg(std::max(0LL, size - 4096));
  std::stringstream ss;
  ss << f.rdbuf();
  std::string s = ss.str();
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  const size_t nl = s.find_last_of('\n');
  if (nl != std::string::npos) s = s.substr(nl + 1);
  if (s.size() > maxLen) s = s.substr(0, maxLen - 3) + "...";
  return s;
}

std::string hostName() {
  char buf[256] = {};
  if (gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}

SweepDir createSweepDir(const Sweep& s, const std::string& dir) {
  SweepDir d{fs::absolute(dir).lexically_normal().string()};
  if (fs::exists(d.file("sweep.json")))
    throw UsageError("the folder already holds a sweep ('voxcam sweep resume " + dir +
                         "' continues it; or choose another --out)",
                     dir);
  std::error_code ec;
  fs::create_directories(fs::path(d.root) / "variants", ec);
  fs::create_directories(fs::path(d.root) / "logs", ec);
  if (ec) throw InputError("cannot create the sweep folder: " + ec.message(), SourceLocation{dir});
  writeTextAtomic(d.file("sweep.json"), sweepToJson(s).dump(1) + "\n");
  return d;
}

Sweep openSweepDir(const std::string& dir) {
  const std::string file = (fs::path(dir) / "sweep.json").string();
  if (!fs::is_regular_file(file))
    throw InputError(
        "not a sweep folder (no sweep.json; 'voxcam sweep SWEEP.json --out DIR' "
        "makes one)",
        SourceLocation{dir});
  return sweepFromJson(scene::readJsonFile(file), file);
}

VariantFiles scanVariant(const SweepDir& d, size_t k) {
  VariantFiles v;
  std::error_code ec;
  if (fs::is_regular_file(fs::path(d.variant(k)) / "metrics.json", ec)) {
    v.state = VariantFiles::Done;
    return v;
  }
  const std::string status = readText(d.exitFile(k));
  v.reason = lastLine(d.errLog(k));
  if (status.empty()) return v;
  const bool signalled = status.rfind("signal ", 0) == 0;
  const int code = signalled ? 128 + std::atoi(status.c_str() + 7) : std::atoi(status.c_str());
  v.exitCode = code;
  // Stopped from outside (scancel, a time limit, Ctrl-C, kill): the result is missing, not
  // wrong. 130 is voxcam's own exit after SIGINT or SIGTERM. Anything else, a crash included,
  // failed; so does exit 0 without a result folder, which no finished task leaves.
  const int sig = code - 128;
  const bool stopped = code == 130 || sig == SIGTERM || sig == SIGKILL || sig == SIGHUP;
  v.state = stopped ? VariantFiles::Missing : VariantFiles::Failed;
  std::string how;
  if (code == 130)
    how = "stopped (interrupted)";
  else if (code > 128)
    how = std::string(stopped ? "stopped" : "crashed") + " (signal " + std::to_string(sig) + ")";
  if (!how.empty())
    v.reason = how + (v.reason.empty() ? "" : ": " + v.reason);
  else if (v.reason.empty())
    v.reason = "exit " + std::to_string(code);
  return v;
}

void clearVariantAttempt(const SweepDir& d, size_t k) {
  std::error_code ec;
  fs::remove(d.exitFile(k), ec);
  std::string prefix = ".";  // piece by piece: GCC 12 -Wrestrict on "." + string (PR 105329)
  prefix += std::to_string(k);
  prefix += ".tmp-";
  for (const auto& e : fs::directory_iterator(fs::path(d.root) / "variants", ec))
    if (e.path().filename().string().rfind(prefix, 0) == 0) fs::remove_all(e.path(), ec);
}

}  // namespace voxcam::sweep
