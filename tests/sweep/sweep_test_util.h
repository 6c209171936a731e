#pragma once
// Shared by the sweep unit tests: a scratch folder with a small base scene and sweep files.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "core/errors.h"

namespace sweep_test {

namespace fs = std::filesystem;

inline fs::path scratch(const std::string& name) {
  const fs::path p =
      fs::path(::testing::TempDir()) / ("sweep_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

inline void write(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary);
  f << text;
}

// The pocket scene of scenes/pocket.json (a generated part: no files needed).
inline const char* kBaseScene = R"({
  "name": "pocket",
  "part": {"generate": "pocket"},
  "blank": "box:0,0,0,50,40,21",
  "tools": {"T1": "flat:10:@30", "T2": "flat:6:@25"},
  "operations": [
    {"type": "rough", "tool": "T1", "stepdown": 3, "stepover": 4, "allowance": 0.3},
    {"type": "finish", "tool": "T2", "stepover": 2}
  ],
  "simulation": {"voxel": 0.5},
  "acceptance": {"max_gouge_mm": 0.02, "max_scallop_mm": 0.05}
})";

inline std::string readFile(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// The error message of f(), "" when it does not throw an InputError.
template <typename F>
std::string inputErrorOf(F&& f) {
  try {
    f();
  } catch (const voxcam::InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace sweep_test
