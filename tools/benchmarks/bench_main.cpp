// voxcam_bench: runs every registered case (or those whose name contains FILTER) and prints one
// Markdown table. Usage: voxcam_bench [--list] [FILTER...]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include "core/errors.h"
#include "tools/benchmarks/bench.h"

namespace voxcam::bench {

namespace {

struct Case {
  std::string name;
  BenchFn fn;
};

// Function-local so registrars in other translation units can run before main in any order.
std::vector<Case>& registry() {
  static std::vector<Case> cases;
  return cases;
}

std::string formatValue(double v) {
  char buf[64];
  const double a = std::abs(v);
  if (a != 0 && (a >= 1e6 || a < 1e-3))
    std::snprintf(buf, sizeof buf, "%.3g", v);
  else
    std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

std::string cell(std::string s) {
  std::replace(s.begin(), s.end(), '|', '/');
  std::replace(s.begin(), s.end(), '\n', ' ');
  return s;
}

}  // namespace

Registrar::Registrar(const char* name, BenchFn fn) { registry().push_back({name, std::move(fn)}); }

double timeMedian(const std::function<void()>& f, int repeats) {
  repeats = std::max(1, repeats);
  std::vector<double> t;
  t.reserve(repeats);
  for (int i = 0; i < repeats; ++i) {
    const auto a = std::chrono::steady_clock::now();
    f();
    t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count());
  }
  std::sort(t.begin(), t.end());
  return repeats % 2 ? t[repeats / 2] : 0.5 * (t[repeats / 2 - 1] + t[repeats / 2]);
}

int benchMain(int argc, char** argv) {
  std::vector<std::string> filters;
  bool list = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--list")) {
      list = true;
    } else if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) {
      std::printf("usage: voxcam_bench [--list] [FILTER...]\n"
                  "Runs the benchmark cases whose name contains any FILTER (all without one)\n"
                  "and prints a Markdown table: case | seconds | metrics | note.\n");
      return 0;
    } else {
      filters.push_back(argv[i]);
    }
  }
  auto cases = registry();
  std::sort(cases.begin(), cases.end(), [](const Case& a, const Case& b) { return a.name < b.name; });
  auto selected = [&](const Case& c) {
    if (filters.empty()) return true;
    for (const auto& f : filters)
      if (c.name.find(f) != std::string::npos) return true;
    return false;
  };
  if (list) {
    for (const auto& c : cases)
      if (selected(c)) std::printf("%s\n", c.name.c_str());
    return 0;
  }
  int failed = 0, ran = 0;
  std::printf("| case | seconds | metrics | note |\n| --- | ---: | --- | --- |\n");
  std::fflush(stdout);
  for (const auto& c : cases) {
    if (!selected(c)) continue;
    ++ran;
    BenchResult r;
    try {
      r = c.fn();
    } catch (const Error& e) {
      r.skipped = true;
      r.note = "error: " + e.line();
      ++failed;
    } catch (const std::exception& e) {
      r.skipped = true;
      r.note = std::string("error: ") + e.what();
      ++failed;
    }
    std::string metrics;
    for (const auto& m : r.metrics) {
      if (!metrics.empty()) metrics += ", ";
      metrics += m.name + " " + formatValue(m.value);
    }
    const std::string secs = r.skipped ? "skipped" : formatValue(r.seconds);
    std::printf("| %s | %s | %s | %s |\n", cell(c.name).c_str(), secs.c_str(),
                cell(metrics).c_str(), cell(r.note).c_str());
    std::fflush(stdout);
  }
  if (ran == 0) {
    std::fprintf(stderr, "voxcam_bench: no case matches\n");
    return 2;
  }
  return failed ? 1 : 0;
}

}  // namespace voxcam::bench

int main(int argc, char** argv) { return voxcam::bench::benchMain(argc, argv); }
