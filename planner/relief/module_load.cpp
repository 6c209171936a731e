#include "planner/relief/module_load.h"

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>

#include "core/errors.h"

namespace voxcam {

namespace {

std::mutex& dirMutex() {
  static std::mutex m;
  return m;
}
std::string& givenDir() {
  static std::string d;
  return d;
}

std::filesystem::path moduleDir() {
  {
    const std::lock_guard<std::mutex> lock(dirMutex());
    if (!givenDir().empty()) return givenDir();
  }
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::path() : exe.parent_path();
}

}  // namespace

void setModuleDir(const std::string& dir) {
  const std::lock_guard<std::mutex> lock(dirMutex());
  givenDir() = dir;
}

void* moduleSymbol(const std::string& file, const char* name, const std::string& purpose) {
  static std::mutex mutex;
  static std::map<std::string, void*> handles;  // never closed: their code stays in use
  const std::lock_guard<std::mutex> lock(mutex);
  void*& h = handles[file];
  const std::string path = (moduleDir() / file).string();
  if (!h) {
    // RTLD_NOW: a missing dependency shows here, as one error line, not as a crash later.
    h = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!h) {
      const char* raw = dlerror();
      std::string e = raw ? raw : "";
      // dlerror says "PATH: why"; the path goes in the (where) part once.
      if (e.rfind(path + ": ", 0) == 0) e = e.substr(path.size() + 2);
      throw ResourceError("cannot load the " + purpose + " module " + file + ": " +
                              (e.empty() ? "unknown dlopen error" : e),
                          path);
    }
  }
  dlerror();
  void* s = dlsym(h, name);
  if (!s) throw ResourceError("the " + purpose + " module lacks " + std::string(name), path);
  return s;
}

}  // namespace voxcam
