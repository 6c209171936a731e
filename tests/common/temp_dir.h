#pragma once
// A fresh folder under the system temp dir for one test, removed (with everything in it) when the
// object goes: `TempDir t("simjob"); t.file("a.ngc")`. The name holds the tag, the process id and
// a per-process counter, so tests of different executables running in parallel (ctest -j) and
// several TempDirs in one test never share a folder.
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <string>
#include <system_error>

namespace voxcam::tests {

class TempDir {
 public:
  explicit TempDir(const std::string& tag = "test") {
    static std::atomic<int> counter{0};
    std::string name = "voxcam_";
    name += tag;
    name += '_';
    name += std::to_string(::getpid());
    name += '_';
    name += std::to_string(counter++);
    path = std::filesystem::temp_directory_path() / name;
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  std::string file(const std::string& name) const { return (path / name).string(); }

  std::filesystem::path path;
};

}  // namespace voxcam::tests
