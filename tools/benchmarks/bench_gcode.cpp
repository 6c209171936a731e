// G-code parse + interpret throughput on a generated 1M-line 3-axis posted program, peak memory
// growth at 100k vs 1M lines (streaming: should not grow with length), and LinuxCNC's rs274
// (from /tmp/lcnc or VOXCAM_RS274, when present) on the same file for a side-by-side ratio.
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "gcode/interpreter.h"
#include "gcode/moves_jsonl.h"
#include "tools/benchmarks/bench.h"

namespace fs = std::filesystem;
using namespace voxcam;
using namespace voxcam::gcode;

namespace {

// A Fusion-like program: mostly `G1 X.. Y.. Z.. F1200` with modal words, rapids between passes
// and one G2/G3 with IJ every ~25 lines. Returns the line count written.
size_t writeProgram(const fs::path& path, size_t lines) {
  std::ofstream f(path);
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> step(-1.0, 1.0);
  f << "(bench)\n(T1 D=6 CR=3 - BALL END MILL)\nG90 G94 G17 G21\nT1 M6\nS12000 M3\nG0 Z10\n";
  size_t n = 6;
  double x = 0, y = 0, z = -1;
  char buf[160];
  while (n < lines - 1) {
    if (n % 2000 == 0) {
      std::snprintf(buf, sizeof buf, "G0 Z10\nX%.4f Y%.4f\nG1 Z%.4f F300\n", x, y, z);
      f << buf;
      n += 3;
      continue;
    }
    if (n % 25 == 0) {
      // Arc: centre 3 mm to +X, end rotated by 60°; alternate the sense.
      const double r = 3, a = (n % 50 == 0 ? 1 : -1) * kPi / 3;
      const double cx = x + r, cy = y;
      const double ex = cx - r * std::cos(a), ey = cy - r * std::sin(a);
      std::snprintf(buf, sizeof buf, "G%d X%.4f Y%.4f I%.4f J0 F1200\n", a > 0 ? 3 : 2, ex, ey, r);
      x = ex;
      y = ey;
    } else {
      x += 2 * step(rng);
      y += 2 * step(rng);
      z = std::clamp(z + 0.1 * step(rng), -5.0, -0.5);
      std::snprintf(buf, sizeof buf, "G1 X%.4f Y%.4f Z%.4f F1200\n", x, y, z);
    }
    f << buf;
    ++n;
  }
  f << "M30\n";
  return n + 1;
}

class CountingSink : public MoveSink {
 public:
  void onMove(const Move& m) override {
    ++count;
    sum += m.to[0];
  }
  size_t count = 0;
  double sum = 0;
};

long statusKb(const char* key) {
  std::ifstream f("/proc/self/status");
  for (std::string l; std::getline(f, l);) {
    if (l.rfind(key, 0) == 0) return std::atol(l.c_str() + std::strlen(key));
  }
  return -1;
}

// Peak RSS growth (kB) while interpreting `path`: resets the high-water mark first.
long peakGrowthKb(const fs::path& path) {
  { std::ofstream("/proc/self/clear_refs") << "5"; }
  const long before = statusKb("VmRSS:");
  CountingSink sink;
  Interpreter in;
  in.runFile(path.string(), sink);
  return statusKb("VmHWM:") - before;
}

double threadCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

double processCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

double childCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_CHILDREN, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

fs::path rs274Root() {
  if (const char* e = std::getenv("VOXCAM_RS274"); e && *e)
    return fs::path(e).parent_path().parent_path().parent_path();
  return "/tmp/lcnc/root";
}

}  // namespace

VOXCAM_BENCH("gcode_interpret_1M_lines") {
  bench::BenchResult r;
  const fs::path dir =
      fs::temp_directory_path() / ("voxcam_bench_gcode_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path big = dir / "big.ngc", small = dir / "small.ngc";
  const size_t nBig = writeProgram(big, 1'000'000);
  const size_t nSmall = writeProgram(small, 100'000);

  // Wall time on a shared machine says little: the per-core figure is lines per CPU second of
  // the interpreting thread (file reading included); both are reported.
  size_t moves = 0;
  std::vector<double> cpu;
  r.seconds = bench::timeMedian(
      [&] {
        const double c0 = threadCpuSeconds();
        CountingSink sink;
        Interpreter in;
        in.runFile(big.string(), sink);
        moves = sink.count;
        cpu.push_back(threadCpuSeconds() - c0);
      },
      5);
  std::sort(cpu.begin(), cpu.end());
  const double cpuS = cpu[cpu.size() / 2];
  r.metrics.push_back({"lines/s (CPU)", nBig / cpuS});
  r.metrics.push_back({"lines/s (wall)", nBig / r.seconds});
  r.metrics.push_back({"moves", double(moves)});
  // What `voxcam gcode moves` does: interpret and write the JSON lines to a file (issue 21's
  // target: >= 3M moves/s written on this machine).
  // CPU: the whole process (the sink writes on a thread of its own, moves_jsonl.h).
  std::vector<double> cpuW;
  const double wall = bench::timeMedian(
      [&] {
        const double c0 = processCpuSeconds();
        writeMovesJsonlFile(big.string(), (dir / "moves.jsonl").string());
        cpuW.push_back(processCpuSeconds() - c0);
      },
      3);
  std::sort(cpuW.begin(), cpuW.end());
  const double cpuWs = cpuW[cpuW.size() / 2];
  r.metrics.push_back({"moves written/s (CPU)", moves / cpuWs});
  r.metrics.push_back({"moves written/s (wall)", moves / wall});
  const long kbSmall = peakGrowthKb(small);
  const long kbBig = peakGrowthKb(big);
  r.metrics.push_back({"peak RSS growth 100k lines MiB", kbSmall / 1024.0});
  r.metrics.push_back({"peak RSS growth 1M lines MiB", kbBig / 1024.0});
  (void)nSmall;

  const fs::path root = rs274Root();
  const fs::path exe = root / "usr/bin/rs274";
  if (fs::exists(exe)) {
    const fs::path tbl = dir / "tool.tbl";
    std::ofstream(tbl) << "T1 P1 D6 Z0\n";
    const std::string cmd = "LD_LIBRARY_PATH=" + (root / "usr/lib").string() + ":" +
                            (root / "usr/lib/x86_64-linux-gnu").string() + " " + exe.string() +
                            " -t " + tbl.string() + " -n 2 -g " + big.string() + " " +
                            (dir / "canon.txt").string() + " </dev/null >/dev/null 2>&1";
    const double c0 = childCpuSeconds();
    const auto a = std::chrono::steady_clock::now();
    const int rc = std::system(cmd.c_str());
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
    const double sc = childCpuSeconds() - c0;
    r.metrics.push_back({"rs274 lines/s (CPU)", nBig / sc});
    r.metrics.push_back({"rs274 lines/s (wall)", nBig / s});
    r.metrics.push_back({"ratio vs rs274 (CPU)", sc / cpuS});
    r.metrics.push_back({"ratio vs rs274 (wall)", s / r.seconds});
    r.metrics.push_back({"gcode moves ratio vs rs274 (CPU)", sc / cpuWs});
    if (rc != 0) r.note = "rs274 exit status " + std::to_string(rc);
  } else {
    r.note = "rs274 not found (shared/tools/lcnc-fetch.sh): no ratio";
  }
  std::error_code ec;
  fs::remove_all(dir, ec);
  return r;
}

// The post on a finishing-like toolpath: 600k feed points in zigzag rows of 1000 over a wavy
// surface (every point changes X and Z, Y once a row), LinuxCNC dialect, 4 decimals — about the
// whole-plan benchmark's finishing pass. Timed: writeProgram into memory (median of 3);
// moves_s: postedMoves alone (the Builder's pass, no text).
#include <sstream>

#include "gcode/post.h"

namespace {

Toolpath postBenchToolpath(size_t n) {
  Toolpath tp;
  Operation op;
  op.name = "finish";
  op.toolSpec = "ball:6";
  op.points.reserve(n);
  const size_t row = 1000;
  for (size_t i = 0; i < n; ++i) {
    const size_t r = i / row, k = i % row;
    const double x = 0.1 * double(r % 2 ? row - 1 - k : k), y = 0.2 * double(r);
    ToolpathPoint p;
    p.p = Vec4d(x, y, 5 + 2 * std::sin(0.05 * x) * std::cos(0.07 * y), 0);
    p.kind = k == 0 ? PointKind::Plunge : PointKind::Feed;
    op.points.push_back(p);
  }
  tp.operations.push_back(std::move(op));
  return tp;
}

}  // namespace

VOXCAM_BENCH("gcode/post 600k points") {
  bench::BenchResult r;
  const Toolpath tp = postBenchToolpath(600'000);
  size_t bytes = 0;
  r.seconds = bench::timeMedian(
      [&] {
        std::ostringstream out;
        gcode::writeProgram(tp, PostOptions{}, out);
        bytes = out.str().size();
      },
      3);
  const double movesS = bench::timeMedian([&] { (void)postedMoves(tp, PostOptions{}); }, 3);
  r.metrics = {{"points", 600000.0}, {"bytes", double(bytes)}, {"moves_s", movesS}};
  return r;
}
