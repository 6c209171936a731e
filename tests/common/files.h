#pragma once
// Whole-file reads and writes for tests (bytes as they are, no newline translation).
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace voxcam::tests {

// The file's bytes; empty when it cannot be read.
inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// Writes `bytes` to p (truncating).
inline void spit(const std::filesystem::path& p, const std::string& bytes) {
  std::ofstream(p, std::ios::binary) << bytes;
}

}  // namespace voxcam::tests
