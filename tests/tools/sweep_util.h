#pragma once
// Shared by the sweep CLI tests: running voxcam (and other commands) from a test, the sweep
// scene they use and the results table without the columns that depend on where a variant ran.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "tests/common/files.h"

namespace sweep_cli {

namespace fs = std::filesystem;

using ::voxcam::tests::slurp;

inline void write(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary);
  f << text;
}

inline std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

struct Result {
  int code = -1;
  std::string out, err;
};

// Runs a shell command line, capturing stdout, stderr and the exit code.
inline Result sh(const std::string& cmdline) {
  static int counter = 0;
  const std::string base = ::testing::TempDir() + "sweep_cli_" + std::to_string(getpid()) + "_" +
                           std::to_string(counter++);
  const std::string cmd =
      cmdline + " >" + quote(base + ".out") + " 2>" + quote(base + ".err") + " </dev/null";
  const int st = std::system(cmd.c_str());
  Result r;
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  r.out = slurp(base + ".out");
  r.err = slurp(base + ".err");
  fs::remove(base + ".out");
  fs::remove(base + ".err");
  return r;
}

inline Result runSweepCli(const std::vector<std::string>& args, const std::string& env = "") {
  std::string cmd = env + (env.empty() ? "" : " ") + quote(VOXCAM_EXE);
  for (const auto& a : args) {
    cmd += ' ';  // piece by piece: GCC 12 -Wrestrict on " " + string (PR 105329)
    cmd += quote(a);
  }
  return sh(cmd);
}

inline fs::path repoRoot() { return fs::path(VOXCAM_TEST_DATA).parent_path().parent_path(); }

inline fs::path scratch(const std::string& name) {
  const fs::path p =
      fs::path(::testing::TempDir()) / ("sweep_e2e_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

// scenes/pocket.json at a coarse voxel: a finishing tool that passes (flat end mills) or leaves
// ball scallops beyond the spec's 0.05 mm, at two stepovers: 6 variants of about a second each.
inline fs::path sixVariantSweep(const fs::path& dir) {
  write(dir / "six.json",
        "{\"scene\": " + nlohmann::json((repoRoot() / "scenes/pocket.json").string()).dump() +
            R"(,
  "vary": {"tools.T2": ["flat:6:@25", "ball:6:@25", "flat:4:@25"],
           "operations[1].stepover": [2, 3]},
  "set": {"simulation.voxel": 0.5, "render.enabled": false},
  "slurm": {"max_parallel": 2}})");
  return dir / "six.json";
}

inline std::vector<std::vector<std::string>> csv(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::string cell;
    bool q = false;
    for (char c : line) {
      if (c == '"')
        q = !q;
      else if (c == ',' && !q)
        cells.push_back(cell), cell.clear();
      else
        cell += c;
    }
    cells.push_back(cell);
    rows.push_back(cells);
  }
  return rows;
}

// results.csv without the columns that say where and how long a variant ran.
inline std::vector<std::vector<std::string>> comparableTable(const fs::path& dir) {
  auto rows = csv(slurp(dir / "results.csv"));
  if (rows.empty()) return rows;
  const std::set<std::string> drop = {"plan_s", "simulate_s", "wall_s", "engine", "host"};
  std::vector<size_t> keep;
  for (size_t i = 0; i < rows[0].size(); ++i)
    if (!drop.count(rows[0][i])) keep.push_back(i);
  for (auto& r : rows) {
    std::vector<std::string> k;
    for (size_t i : keep) k.push_back(i < r.size() ? r[i] : "<none>");
    r = k;
  }
  return rows;
}

inline size_t col(const std::vector<std::string>& header, const std::string& name) {
  return size_t(std::find(header.begin(), header.end(), name) - header.begin());
}

// The variant the table says is the fastest that passes (-1 when none passes).
inline int fastestPassing(const fs::path& dir) {
  const auto rows = csv(slurp(dir / "results.csv"));
  const size_t st = col(rows[0], "status"), ct = col(rows[0], "cycle_time_s");
  int best = -1;
  double bestT = 1e300;
  for (size_t i = 1; i < rows.size(); ++i)
    if (rows[i][st] == "pass" && std::stod(rows[i][ct]) < bestT)
      bestT = std::stod(rows[i][ct]), best = std::stoi(rows[i][0]);
  return best;
}

}  // namespace sweep_cli
