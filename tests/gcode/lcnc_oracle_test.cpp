// Oracle: LinuxCNC's own interpreter (rs274, extracted by shared/tools/lcnc-fetch.sh) run through
// shared/tools/rs274_canon.py --mm --machine --lenient on LinuxCNC's ncfiles, the posted corpus,
// our own posts (tests/gcode/golden/post_*) and programs written for it (golden/oracle_*);
// our interpreter must give the same motions: kind, end points, arc centres, sense and turns,
// source line and the feed of moves with XYZ motion, within rs274's printed precision (4 decimals
// of the program unit). Files listed in
// tests/gcode/oracle_unsupported.md are skipped; references are cached under the build dir.
// Skips when rs274, python3 or the script is absent. VOXCAM_RS274 may name the rs274 binary.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <regex>
#include <system_error>
#include <sstream>
#include <thread>

#include "core/errors.h"
#include "gcode/interpreter.h"

namespace fs = std::filesystem;
using namespace voxcam;
using namespace voxcam::gcode;

namespace {

std::string readAll(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

uint64_t fnv1a(const std::string& s, uint64_t h = 1469598103934665603ull) {
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

// LinuxCNC's root: VOXCAM_RS274=<root>/usr/bin/rs274, else /tmp/lcnc/root (lcnc-fetch.sh).
fs::path lcncRoot() {
  if (const char* e = std::getenv("VOXCAM_RS274"); e && *e) {
    const fs::path bin(e);
    if (fs::exists(bin)) return bin.parent_path().parent_path().parent_path();
    return {};
  }
  const fs::path root = "/tmp/lcnc/root";
  return fs::exists(root / "usr/bin/rs274") ? root : fs::path{};
}

std::string shellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// The controller's power-on units a file relies on (Estlcam writes no G20/G21).
bool defaultInch(const std::string& name) { return name.rfind("estlcam", 0) == 0; }

// Files that use cutter radius compensation are run on both sides with every tool of this
// diameter (rs274_canon.py --tool-diameter; its default 0 would make G41/G42 a no-op). Small
// enough for every inside arc of LinuxCNC's comp demos, large enough to move every path.
constexpr double kCompToolDiameterMm = 2.54;
bool usesCutterComp(const std::string& text) {
  static const std::regex comp(R"((^|[^A-Za-z<_#])[Gg]0*4[12](\.1)?(?![0-9]))");
  return std::regex_search(text, comp);
}

struct Unsupported {
  std::map<std::string, std::string> reasons;  // file name -> reason
};

Unsupported readUnsupported(const fs::path& md) {
  Unsupported u;
  std::ifstream f(md);
  const std::regex row(R"(^\|\s*`([^`]+)`\s*\|\s*([^|]*?)\s*\|)");
  for (std::string l; std::getline(f, l);) {
    std::smatch m;
    if (std::regex_search(l, m, row)) u.reasons[m[1]] = m[2];
  }
  return u;
}

struct RefMove {
  std::string kind;
  int line = -1;  // -1: null (a subroutine file's own N words)
  Vec4d start, end;
  Vec3d center = Vec3d::Zero();
  std::string plane;
  int rotation = 0;
  Vec2d startBC = Vec2d::Zero(), endBC = Vec2d::Zero();
  double feed = -1;  // units/min converted to mm/min by --mm; -1 for rapids
};

struct Reference {
  int rc = 0;
  std::vector<RefMove> moves;
  std::vector<std::string> otherKinds;  // probe, nurbs, rigid_tap … (unsupported by design)
  std::string error;
};

Reference parseReference(const fs::path& jsonl, int rc) {
  Reference r;
  r.rc = rc;
  std::ifstream f(jsonl);
  for (std::string l; std::getline(f, l);) {
    if (l.empty()) continue;
    const auto j = nlohmann::json::parse(l);
    const std::string k = j.at("kind");
    if (k == "rapid" || k == "feed" || k == "arc") {
      RefMove m;
      m.kind = k;
      m.line = j.contains("line") && j["line"].is_number() ? j["line"].get<int>() : -1;
      const auto& s = j.at("start");
      const auto& e = j.at("end");
      if (!s.is_array() || !e.is_array()) {  // after a NURBS_FEED the start is unknown
        r.otherKinds.push_back(k + " without a known start");
        continue;
      }
      m.start = Vec4d(s[0], s[1], s[2], s[3]);
      m.end = Vec4d(e[0], e[1], e[2], e[3]);
      if (j.contains("feed") && j["feed"].is_number()) m.feed = j["feed"];
      m.startBC = Vec2d(s[4], s[5]);
      m.endBC = Vec2d(e[4], e[5]);
      if (k == "arc") {
        const auto& c = j.at("center");
        m.center = Vec3d(c[0], c[1], c[2]);
        m.plane = j.at("plane");
        m.rotation = j.at("rotation");
      }
      r.moves.push_back(m);
    } else if (k == "error") {
      r.error = j.value("message", "");
    } else if (k != "dwell" && k != "skipped" && k != "event") {
      r.otherKinds.push_back(k);
    }
  }
  return r;
}

struct Job {
  fs::path file;
  fs::path cache;  // <cache>/<name>.<hash>.jsonl (+ .rc)
};

int runReference(const fs::path& script, const fs::path& root, const Job& j) {
  const std::string tmp = j.cache.string() + ".tmp";
  // LinuxCNC 2.9 keeps its tool table in a memory-mapped file, $HOME/.tool.mmap: two rs274 runs
  // sharing one HOME overwrite each other's table ("Requested tool 1 not found in the tool
  // table"). Each run gets a HOME of its own.
  const fs::path home = j.cache.string() + ".home";
  fs::create_directories(home);
  std::string cmd = "HOME=" + shellQuote(home.string()) + " python3 " + shellQuote(script.string()) + " " + shellQuote(j.file.string()) +
                    " --mm --machine --lenient --lcnc-root " + shellQuote(root.string());
  if (defaultInch(j.file.filename().string())) cmd += " --preamble G20";
  if (usesCutterComp(readAll(j.file))) {
    char d[32];
    std::snprintf(d, sizeof d, " --tool-diameter %.4f", kCompToolDiameterMm);
    cmd += d;
  }
  cmd += " -o " + shellQuote(tmp) + " 2>" + shellQuote(j.cache.string() + ".err") + " </dev/null";
  const int status = std::system(cmd.c_str());
  const int rc = WIFEXITED(status) ? WEXITSTATUS(status) : 99;
  std::error_code ec;
  fs::remove_all(home, ec);
  if (rc <= 1) {
    fs::rename(tmp, j.cache);
    std::ofstream(j.cache.string() + ".rc") << rc;
  }
  return rc;
}

double planeMismatch(const Move& m, const RefMove& r, double tol, std::string& what) {
  // rs274 planes: XY, XZ (our ZX), YZ.
  const Plane want = r.plane == "XY" ? Plane::XY : r.plane == "XZ" ? Plane::ZX : Plane::YZ;
  if (m.plane != want) {
    what = "plane";
    return kInf;
  }
  const bool cw = r.rotation < 0;
  const int turns = std::abs(r.rotation) - 1;
  if (m.cw != cw || m.turns != turns) {
    what = "sense/turns";
    return kInf;
  }
  int u = 0, v = 1;
  if (want == Plane::ZX) u = 2, v = 0;
  if (want == Plane::YZ) u = 1, v = 2;
  const double d =
      std::max(std::abs(m.center[u] - r.center[u]), std::abs(m.center[v] - r.center[v]));
  if (d > tol) what = "centre";
  return d;
}

struct FileResult {
  std::string name;
  size_t refMoves = 0, ourMoves = 0;
  size_t feedMismatches = 0;  // informational: feeds are not part of the contract checked here
  std::string firstFeedMismatch;
  bool matched = false;
  std::string detail;
};

bool releasedBy(const MoveList& moves, size_t i, int line) {
  for (size_t k = i + 1; k < moves.size() && k <= i + 4; ++k)
    if (moves[k].line == line) return true;
  return false;
}

FileResult compareFile(const fs::path& file, const Reference& ref) {
  FileResult res;
  res.name = file.filename().string();
  res.refMoves = ref.moves.size();
  const std::string text = readAll(file);
  // 1.5 units of the 4th decimal, in inches when the program uses them.
  static const std::regex g20(R"((^|[^A-Za-z<_])[Gg]0*20(?![0-9.]))");
  const bool inch = defaultInch(res.name) || std::regex_search(text, g20);
  const double tol = 1.5e-4 * (inch ? 25.4 : 1.0);
  const double tolA = 1.5e-4;

  InterpreterOptions opts;
  opts.defaultUnits = defaultInch(res.name) ? Units::Inch : Units::Mm;
  const bool comp = usesCutterComp(text);
  // "G20 F60" in one block: F is read (step 4) before the units change (step 16). A real
  // LinuxCNC keeps the physical feed across the change (emccanon GET_EXTERNAL_FEED_RATE
  // converts: 60 mm/min), as voxcam does; the standalone rs274's canon keeps the number (60
  // in/min). Feeds of such a file are only reported.
  static const std::regex feedWithUnits(
      R"((^|\n)[^(\n]*([Gg]0*2[01][^0-9.][^\n]*[Ff][0-9.]|[Ff][0-9.][^\n]*[Gg]0*2[01]([^0-9.]|$)))");
  const bool feedsInformational = std::regex_search(text, feedWithUnits);
  if (comp) {
    // rs274_canon.py's table: T1..T99 and every number in the file; T0 (no tool) has none.
    for (int t = 1; t < 1000; ++t) {
      ToolDef d;
      d.number = t;
      d.diameter = kCompToolDiameterMm;
      opts.toolTable[t] = d;
    }
  }
  opts.onWarning = [](const Diagnostic&) {};
  MoveCollector c;
  std::string ourError;
  try {
    Interpreter in(opts);
    in.runFile(file.string(), c);
  } catch (const voxcam::Error& e) {
    ourError = e.line();
  }
  res.ourMoves = c.moves.size();
  if (!ref.otherKinds.empty()) {
    res.detail = "rs274 emits " + ref.otherKinds.front() + " (not a motion voxcam models)";
    return res;
  }
  if (ref.rc != 0 && ourError.empty()) {
    res.detail = "rs274 stops (" + ref.error + ") but voxcam runs to the end";
    return res;
  }
  if (ref.rc == 0 && !ourError.empty()) {
    res.detail = "voxcam stops: " + ourError;
    return res;
  }
  // On an error both must have produced the same motions before it.
  if (c.moves.size() != ref.moves.size()) {
    res.detail = "motion count " + std::to_string(c.moves.size()) + " vs rs274 " +
                 std::to_string(ref.moves.size());
    if (!ourError.empty()) res.detail += " (voxcam: " + ourError + ")";
  }
  const size_t n = std::min(c.moves.size(), ref.moves.size());
  for (size_t i = 0; i < n; ++i) {
    const Move& m = c.moves[i];
    const RefMove& r = ref.moves[i];
    std::string what;
    const char* kind = m.kind == MoveKind::Rapid  ? "rapid"
                       : m.kind == MoveKind::Feed ? "feed"
                                                  : "arc";
    if (r.kind != kind)
      what = std::string("kind ") + kind + " vs " + r.kind;
    // Under compensation rs274 prints a move when a later block releases it from the queue,
    // with the line being read then; ours keep the commanding line. So rs274's line must be
    // ours or a later one (G40 and M2 release too), or the line of one of our next few moves
    // (a loop jumped back).
    else if (r.line >= 0 && r.line != m.line &&
             !(comp && (r.line > m.line || releasedBy(c.moves, i, r.line))))
      what = "line " + std::to_string(m.line) + " vs " + std::to_string(r.line);
    else if ((m.to.head<3>() - r.end.head<3>()).cwiseAbs().maxCoeff() > tol)
      what = "end point";
    else if (std::abs(m.to[3] - r.end[3]) > tolA)
      what = "A";
    else if ((m.toBC - r.endBC).cwiseAbs().maxCoeff() > tolA ||
             (m.fromBC - r.startBC).cwiseAbs().maxCoeff() > tolA)
      what = "B/C";
    else if (r.kind == "arc")
      planeMismatch(m, r, tol, what);
    // Feeds: checked where start and end differ in XYZ (mm/min). rs274_canon.py --mm leaves F
    // unconverted when they do not (an A-only move's F is deg/min in LinuxCNC, also in G20; a
    // full circle is caught by the same rule), so those differences are only reported.
    const bool xyz = (r.end.head<3>() - r.start.head<3>()).norm() > 1e-9;
    if (what.empty() && xyz && r.feed >= 0 && m.kind != MoveKind::Rapid &&
        std::abs(m.feed - r.feed) > 1e-4 * r.feed + tol) {
      if (!feedsInformational) {
        what = "feed " + std::to_string(m.feed) + " vs " + std::to_string(r.feed);
      } else if (res.feedMismatches++ == 0) {
        res.firstFeedMismatch = "line " + std::to_string(m.line) + ": F " +
                                std::to_string(m.feed) + " vs rs274 " + std::to_string(r.feed) +
                                " (F and G20/G21 in one block)";
      }
    }
    // An A-only move's F is deg/min on both sides and must match; a full circle (start = end
    // in XYZ) is only reported, since rs274_canon.py leaves its F unconverted.
    const bool aOnly = !xyz && r.kind != "arc" &&
                       (std::abs(r.end[3] - r.start[3]) > 1e-9 || (r.endBC - r.startBC).norm() > 1e-9);
    if (what.empty() && aOnly && r.feed >= 0 && m.kind != MoveKind::Rapid &&
        std::abs(m.feed - r.feed) > 1e-4 * r.feed + 1e-6) {
      what = "A-only feed " + std::to_string(m.feed) + " deg/min vs " + std::to_string(r.feed);
    }
    if (what.empty() && !xyz && !aOnly && r.feed >= 0 && m.kind != MoveKind::Rapid &&
        std::abs(m.feed - r.feed) > 1e-4 * r.feed + tol) {
      if (res.feedMismatches++ == 0) {
        res.firstFeedMismatch = "line " + std::to_string(m.line) + ": F " + std::to_string(m.feed) +
                                " vs rs274 " + std::to_string(r.feed);
      }
    }
    if (!what.empty()) {
      std::ostringstream s;
      s << std::setprecision(10) << "move " << i << " (line " << m.line << "): " << what
        << "; ours to [" << m.to.transpose() << "] rs274 [" << r.end.transpose() << "]";
      if (r.kind == "arc")
        s << " centre ours [" << m.center.transpose() << "] rs274 [" << r.center.transpose() << "]";
      res.detail = s.str();
      return res;
    }
  }
  res.matched = res.detail.empty();
  return res;
}

}  // namespace

TEST(LcncOracle, MotionsMatchRs274) {
  const fs::path root = lcncRoot();
  if (root.empty())
    GTEST_SKIP() << "LinuxCNC rs274 not found (run shared/tools/lcnc-fetch.sh or set VOXCAM_RS274)";
  if (std::system("python3 -c 'import sys' >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "python3 not found";
  const fs::path corpus = VOXCAM_CORPUS;
  const fs::path script = corpus.parent_path() / "tools" / "rs274_canon.py";
  if (!fs::exists(script)) GTEST_SKIP() << "rs274_canon.py not found at " << script;

  std::vector<fs::path> files;
  const fs::path ncfiles = root / "usr/share/linuxcnc/ncfiles";
  if (fs::exists(ncfiles)) {
    for (const auto& e : fs::directory_iterator(ncfiles)) {
      if (e.is_regular_file() && e.path().extension() == ".ngc") files.push_back(e.path());
    }
  }
  if (fs::exists(corpus / "gcode")) {
    for (const auto& e : fs::directory_iterator(corpus / "gcode")) {
      if (e.is_regular_file() && e.path().extension() != ".json" && e.path().extension() != ".md") {
        files.push_back(e.path());
      }
    }
  }
  // Our own posts (golden files of post_test): the real controller must read them as we do.
  const fs::path golden = fs::path(VOXCAM_TEST_DATA).parent_path() / "gcode" / "golden";
  if (fs::exists(golden)) {
    for (const auto& e : fs::directory_iterator(golden)) {
      const std::string n = e.path().filename().string();
      // Our posts, and programs written for this comparison (oracle_*.ngc: cycle corners,
      // compensation cases).
      if (e.is_regular_file() && (n.rfind("post_", 0) == 0 || n.rfind("oracle_", 0) == 0))
        files.push_back(e.path());
    }
  }
  std::sort(files.begin(), files.end(),
            [](const fs::path& a, const fs::path& b) { return a.filename() < b.filename(); });
  ASSERT_FALSE(files.empty());

  const Unsupported unsupported =
      readUnsupported(fs::path(VOXCAM_TEST_DATA).parent_path() / "gcode" / "oracle_unsupported.md");
  const fs::path cacheDir = fs::path(VOXCAM_BINARY_DIR) / "oracle_cache";
  fs::create_directories(cacheDir);
  const std::string scriptText = readAll(script);

  std::vector<Job> jobs, missing;
  for (const fs::path& f : files) {
    if (unsupported.reasons.count(f.filename().string())) continue;
    const std::string text = readAll(f);
    const std::string mode = std::string(defaultInch(f.filename().string()) ? "in" : "mm") +
                             (usesCutterComp(text) ? "comp" + std::to_string(kCompToolDiameterMm)
                                                   : std::string());
    const uint64_t h = fnv1a(text, fnv1a(scriptText, fnv1a(mode)));
    char hex[20];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
    Job j{f, cacheDir / (f.filename().string() + "." + hex + ".jsonl")};
    jobs.push_back(j);
    if (!fs::exists(j.cache.string() + ".rc")) missing.push_back(j);
  }
  // Fill the cache two at a time (rs274 starts slowly; the machine has 2 cores).
  std::atomic<size_t> next{0};
  std::vector<std::thread> pool;
  for (int t = 0; t < 2; ++t) {
    pool.emplace_back([&] {
      for (size_t i; (i = next++) < missing.size();) runReference(script, root, missing[i]);
    });
  }
  for (auto& t : pool) t.join();

  size_t compared = 0, matched = 0, withMotion = 0, motions = 0;
  std::ostringstream table;
  for (const Job& j : jobs) {
    const std::string rcPath = j.cache.string() + ".rc";
    if (!fs::exists(rcPath)) {
      ADD_FAILURE() << j.file.filename() << ": rs274_canon.py failed (see " << j.cache << ".err)";
      continue;
    }
    const int rc = std::stoi(readAll(rcPath));
    const FileResult r = compareFile(j.file, parseReference(j.cache, rc));
    ++compared;
    matched += r.matched;
    if (r.refMoves > 0) ++withMotion;
    if (r.matched) motions += r.refMoves;
    table << (r.matched ? "  ok    " : "  FAIL  ") << std::left << std::setw(56) << r.name
          << " rs274 " << std::setw(6) << r.refMoves << " voxcam " << std::setw(6) << r.ourMoves
          << " " << r.detail;
    if (r.feedMismatches)
      table << " (feed differs on " << r.feedMismatches << " moves, first " << r.firstFeedMismatch
            << ")";
    table << "\n";
    EXPECT_TRUE(r.matched) << r.name << ": " << r.detail;
  }
  std::cout << table.str();
  std::cout << "oracle: compared " << compared << ", matched " << matched << ", unsupported "
            << unsupported.reasons.size() << " (tests/gcode/oracle_unsupported.md); " << withMotion
            << " compared files have motions, " << motions << " motions matched\n";
  for (const auto& [f, why] : unsupported.reasons)
    std::cout << "  unsupported " << f << ": " << why << "\n";
}
