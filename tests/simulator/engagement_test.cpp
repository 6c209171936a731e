// Engagement per move (engagement.h) and `voxcam optimize` (optimize_job.h) against analytic
// truths: a full-width slot, a 10 % side cut, a ramp, a move in air, the feed that holds a chip
// load, a split at a step in the wall height, the stock byte-identical after optimising, a
// program already at its target left as it is, and the bad inputs.
#include "simulator/engagement.h"

#include <gtest/gtest.h>
#include <unistd.h>
#if defined(VOXCAM_HAVE_OPENMP)
#include <omp.h>
#endif

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "core/errors.h"
#include "simulator/job_common.h"
#include "simulator/optimize_job.h"
#include "simulator/simulate_job.h"
#include "simulator/simulation.h"
#include "simulator/stock.h"

namespace voxcam::simulator {
namespace {

namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;
constexpr double kVoxel = 0.05;
const std::string kTool = R"({"type": "flat", "D": 6, "flutes": 2})";
const std::string kBlank = "box:0,-5,-4,22,5,0";
// The side cuts need only the block's +Y edge.
const std::string kSideBlank = "box:0,2,-3,22,5,0";

struct TempDir {
  fs::path path;
  explicit TempDir(const char* tag) {
    path = fs::temp_directory_path() /
           (std::string("voxcam_eng_") + tag + "_" + std::to_string(::getpid()));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
  std::string write(const std::string& name, const std::string& text) const {
    const std::string p = (path / name).string();
    std::ofstream(p) << text;
    return p;
  }
};

std::string readAll(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

struct EngRun {
  SimulationRun run;
  std::vector<MoveEngagement> eng;
  // The engagement of the move from source line `line`.
  const MoveEngagement& at(int line) const {
    for (size_t i = 0; i < run.sim->moves().size(); ++i)
      if (run.sim->moves()[i].line == line) return eng[i];
    throw std::runtime_error("no move from that line");
  }
};

EngRun simulate(const std::string& prog, const std::string& blank = kBlank) {
  EngRun r;
  r.run = runSimulation(prog, "mm", {kTool}, blank, kVoxel, Backend::Cpu, false, {}, {}, true);
  r.eng = computeEngagement(*r.run.sim, {});
  return r;
}

// A slot along X at depth 2 through the block (y = 0 is its middle): line 6 enters from air,
// line 7 a steady full-width cut (its front stops 1 mm short of the block's end).
const char* kSlot =
    "G21 G90 G17\n"
    "G0 Z5\n"
    "G0 X-5 Y0\n"
    "S10000 M3\n"
    "G1 Z-2 F300\n"
    "G1 X10 F1000\n"
    "G1 X18\n"
    "G0 Z5\n"
    "M2\n";

// A side cut of ae = 0.6 = 10 % of D on the block's +Y face (y = 5): the tool's centre at
// y = 5 + 3 − 0.6.
const char* kSide =
    "G21 G90 G17\n"
    "G0 Z5\n"
    "G0 X-5 Y7.4\n"
    "S10000 M3\n"
    "G1 Z-2 F300\n"
    "G1 X10 F1000\n"
    "G1 X18\n"
    "G0 Z5\n"
    "M2\n";

TEST(Engagement, FullWidthSlotIsDWide180Degrees) {
  TempDir tmp("slot");
  const EngRun r = simulate(tmp.write("slot.ngc", kSlot));
  const MoveEngagement& e = r.at(7);
  EXPECT_TRUE(e.cuts);
  EXPECT_NEAR(e.aeMm, 6.0, 0.06);
  EXPECT_NEAR(e.apMm, 2.0, 0.06);
  EXPECT_NEAR(e.angleRad * 180 / kPi, 180.0, 1.0);
  EXPECT_NEAR(e.volumeMm3, 6.0 * 2.0 * 8.0, 0.01 * 96);
  EXPECT_NEAR(e.mrrMm3Min, 12.0 * 1000, 0.01 * 12000);
  const double fz = 1000.0 / (2 * 10000);
  EXPECT_DOUBLE_EQ(e.fzMm, fz);
  EXPECT_NEAR(e.hexMm, fz, 1e-12);               // the arc holds 90°: hex = fz
  EXPECT_NEAR(e.hmMm, fz * 2 / kPi, 0.01 * fz);  // mean of fz·sin θ over 0..π
}

TEST(Engagement, TenPercentSideCut) {
  TempDir tmp("side");
  const EngRun r = simulate(tmp.write("side.ngc", kSide), kSideBlank);
  const MoveEngagement& e = r.at(7);
  EXPECT_TRUE(e.cuts);
  EXPECT_NEAR(e.aeMm, 0.6, 0.05);
  EXPECT_NEAR(e.apMm, 2.0, 0.06);
  const double phi = std::acos(1 - 2 * 0.1);  // 36.87°
  EXPECT_NEAR(e.angleRad, phi, 2.0 * kPi / 180);
  const double fz = 0.05;
  // hex = fz·sin φ for an arc under 90°, from the measured angle and against the analytic one.
  EXPECT_NEAR(e.hexMm, fz * std::sin(e.angleRad), 1e-12);
  EXPECT_NEAR(e.hexMm, fz * std::sin(phi), 0.06 * fz * std::sin(phi));
  EXPECT_NEAR(e.volumeMm3, 0.6 * 2 * 8, 0.06 * 9.6);
}

TEST(Engagement, RampAndAirMove) {
  TempDir tmp("ramp");
  const std::string prog = tmp.write("ramp.ngc",
                                     "G21 G90 G17\n"
                                     "G0 Z5\n"
                                     "G0 X-5 Y0\n"
                                     "S10000 M3\n"
                                     "G1 Z0.5 F500\n"  // 5: air
                                     "G1 Z0 F1000\n"   // 6: air, descending
                                     "G1 X15 Z-2\n"    // 7: ramp 1:10 into the block
                                     "G0 Z5\n"
                                     "M2\n");
  const EngRun r = simulate(prog, "box:0,-4,-3,19,4,0");
  const MoveEngagement& air = r.at(5);
  EXPECT_FALSE(air.cuts);
  EXPECT_LT(air.volumeMm3, 1e-3);
  EXPECT_EQ(air.hexMm, 0.0);
  const MoveEngagement& e = r.at(7);
  EXPECT_TRUE(e.cuts);
  const double alpha = std::atan(0.1), fz = 0.05;
  EXPECT_NEAR(e.descent, alpha, 1e-12);
  EXPECT_NEAR(e.angleRad * 180 / kPi, 180.0, 1.0);
  EXPECT_NEAR(e.apMm, 2.0, 0.08);
  // Side edges see fz·cos α, the bottom fz·sin α.
  EXPECT_NEAR(e.hexMm, fz * std::cos(alpha), 1e-12);
}

TEST(Engagement, SimulateJobWritesLinesAndSummaryOnlyWhenAsked) {
  TempDir tmp("job");
  const std::string prog = tmp.write("slot.ngc", kSlot);
  SimulateJobOptions o;
  o.gcodePath = prog;
  o.blank = kBlank;
  o.tools = {kTool};
  o.voxel = 0.1;
  o.progress = false;
  o.writeStl = false;
  o.backend = Backend::Cpu;
  o.outDir = (tmp.path / "plain").string();
  const nlohmann::json plain = runSimulateJob(o);
  EXPECT_FALSE(plain.contains("engagement"));
  o.outDir = (tmp.path / "eng").string();
  o.engagementPath = (tmp.path / "eng.jsonl").string();
  const nlohmann::json m = runSimulateJob(o);
  ASSERT_TRUE(m.contains("engagement"));
  const auto& t = m["engagement"]["per_tool"]["T0"];
  EXPECT_NEAR(t["ae_max_mm"].get<double>(), 6.0, 0.12);
  EXPECT_NEAR(t["hex_max_mm"].get<double>(), 0.05, 1e-9);
  std::ifstream f(o.engagementPath);
  std::string line;
  size_t n = 0;
  while (std::getline(f, line)) {
    const auto j = nlohmann::json::parse(line);
    EXPECT_TRUE(j.contains("ae_mm") && j.contains("hex_mm") && j.contains("line"));
    ++n;
  }
  EXPECT_EQ(n, m["moves"].get<size_t>());
  // The cut is the same with and without recording.
  EXPECT_EQ(readAll((tmp.path / "plain/stock.vxs").string()),
            readAll((tmp.path / "eng/stock.vxs").string()));
}

TEST(Engagement, RecordDoesNotDependOnTheThreadCount) {
  TempDir tmp("threads");
  const std::string prog = tmp.write("slot.ngc", kSlot);
  auto record = [&](int threads) {
#if defined(VOXCAM_HAVE_OPENMP)
    const int before = omp_get_max_threads();
    omp_set_num_threads(threads);
#else
    (void)threads;
#endif
    SimulationRun r =
        runSimulation(prog, "mm", {kTool}, kBlank, 0.1, Backend::Cpu, false, {}, {}, true);
#if defined(VOXCAM_HAVE_OPENMP)
    omp_set_num_threads(before);
#endif
    return r.sim->engagementRecord();
  };
  const auto one = record(1), two = record(2);
  EXPECT_EQ(one.binStart, two.binStart);
  EXPECT_EQ(one.mass, two.mass);
  EXPECT_EQ(one.hlo, two.hlo);
  EXPECT_EQ(one.hhi, two.hhi);
  EXPECT_EQ(one.slo, two.slo);
  EXPECT_EQ(one.shi, two.shi);
}

TEST(Engagement, RecordedOnTheCpuOnly) {
  // The CUDA removal does not record engagement yet: Auto runs the CPU, Cuda is refused.
  Aabb box;
  box.extend(Vec3d(0, 0, -2));
  box.extend(Vec3d(4, 4, 0));
  Stock stock = Stock::box(box, 0.25);
  SimulationOptions so;
  so.engagement = true;
  so.progress = false;
  so.backend = Backend::Auto;
  {
    Simulation sim(stock, {{1, Cutter::flat(2)}}, so);
    EXPECT_EQ(sim.backend(), Backend::Cpu);
  }
  so.backend = Backend::Cuda;
  EXPECT_THROW(Simulation(stock, {{1, Cutter::flat(2)}}, so), UsageError);
}

OptimizeJobOptions optimizeOptions(const TempDir& tmp, const std::string& prog) {
  OptimizeJobOptions o;
  o.gcodePath = prog;
  o.blank = kSideBlank;
  o.tools = {kTool};
  o.voxel = kVoxel;
  o.progress = false;
  o.backend = Backend::Cpu;
  o.outDir = (tmp.path / "out").string();
  return o;
}

// The modal F in effect on the first line of `text` that starts with `prefix`.
double feedOf(const std::string& text, const std::string& prefix) {
  std::istringstream in(text);
  std::string l;
  double f = -1;
  while (std::getline(in, l)) {
    const size_t p = l.find('F');
    if (p != std::string::npos && l[0] != '(') f = std::stod(l.substr(p + 1));
    if (l.rfind(prefix, 0) == 0) return f;
  }
  return -2;
}

TEST(Optimize, HoldsAChipLoadAndProvesTheStock) {
  TempDir tmp("chip");
  const std::string prog = tmp.write("side.ngc", kSide);
  OptimizeJobOptions o = optimizeOptions(tmp, prog);
  o.chipLoadMm = 0.02;
  o.minSegmentMm = 5;  // no piece for the 2 mm in air before the cut: every line keeps its length
  const nlohmann::json m = runOptimizeJob(o);
  const auto& fo = m["feed_optimization"];
  EXPECT_EQ(m["verdict"], "pass");
  EXPECT_TRUE(fo["proof"]["stock_identical"].get<bool>());
  EXPECT_TRUE(fo["proof"]["geometry_identical"].get<bool>());
  const std::string out = readAll(o.outDir + "/optimized.ngc");
  // hex = fz·sin φ = 0.02 with sin φ = 0.6: F = 0.02 · 2 · 10000 / 0.6.
  const double expect = 0.02 * 2 * 10000 / 0.6;
  EXPECT_NEAR(feedOf(out, "G1 X18"), expect, 0.06 * expect);
  EXPECT_NEAR(fo["peak_hex_mm"]["after"].get<double>(), 0.02, 0.06 * 0.02);
  EXPECT_NEAR(fo["peak_hex_mm"]["before"].get<double>(), 0.05 * 0.6, 0.06 * 0.03);
  EXPECT_NE(out.find("(voxcam optimize: feeds hold chip load 0.02 mm/tooth)"), std::string::npos);
  EXPECT_EQ(readAll(prog), kSide);  // the original is never touched
  // Only F words changed: the program without F words and header comments is the original.
  auto strip = [](std::string s) {
    s = std::regex_replace(s, std::regex("\\(voxcam optimize[^\n]*\n"), "");
    return std::regex_replace(s, std::regex(" ?F[0-9.]+"), "");
  };
  EXPECT_EQ(strip(out), strip(kSide));
}

TEST(Optimize, ProgramAtTargetIsUnchanged) {
  TempDir tmp("same");
  // The side cut already at the chip load's feed (667 mm/min); the approach descends in air at
  // its programmed feed, which a descending move never exceeds.
  std::string text = kSide;
  text = std::regex_replace(text, std::regex("F1000"), "F667");
  const std::string prog = tmp.write("side.ngc", text);
  OptimizeJobOptions o = optimizeOptions(tmp, prog);
  o.chipLoadMm = 0.02;
  o.minSegmentMm = 5;  // the 2 mm in air before the cut stays part of its line
  const nlohmann::json m = runOptimizeJob(o);
  EXPECT_TRUE(m["feed_optimization"]["unchanged"].get<bool>());
  EXPECT_EQ(readAll(o.outDir + "/optimized.ngc"), text);
}

TEST(Optimize, StepInWallHeightSplitsAtTheStep) {
  TempDir tmp("step");
  // Face the block's top down to Z-1 for X < 10 (three passes along Y, a straight wall at
  // X = 10), then a 10 % side cut at Z-2 along X: its wall is 1 mm high before X = 10, 2 mm after.
  const std::string prog = tmp.write("step.ngc",
                                     "G21 G90 G17\n"
                                     "G0 Z5\n"
                                     "S10000 M3\n"
                                     "G0 X7 Y-9\n"
                                     "G1 Z-1 F300\n"
                                     "G1 Y9 F800\n"
                                     "G1 X2\n"
                                     "G1 Y-9\n"
                                     "G1 X-3\n"
                                     "G1 Y9\n"
                                     "G0 Z5\n"
                                     "G0 X-5 Y7.4\n"
                                     "G1 Z-2 F300\n"
                                     "G1 X20 F1000\n"
                                     "G0 Z5\n"
                                     "M2\n");
  OptimizeJobOptions o = optimizeOptions(tmp, prog);
  // Holding a removal rate: the feed halves where the wall doubles.
  o.mrrMm3Min = 600;
  o.maxFeed = 3000;
  const nlohmann::json m = runOptimizeJob(o);
  const auto& fo = m["feed_optimization"];
  EXPECT_TRUE(fo["proof"]["stock_identical"].get<bool>()) << fo["proof"].dump();
  EXPECT_TRUE(fo["proof"]["geometry_identical"].get<bool>());
  EXPECT_GE(fo["moves_split"].get<int>(), 1);
  const std::string out = readAll(o.outDir + "/optimized.ngc");
  // The first piece boundary after the approach: where the tool's front first reaches the
  // taller wall, at X = 10 − √(R² − (R − ae)²) = 10 − 1.8 on the inner edge of the arc.
  std::smatch sm;
  std::vector<double> xs, fs;
  std::string::const_iterator it = out.begin();
  const std::regex piece("G1 X([-0-9.]+) Y7\\.4 Z-2 F([0-9.]+)");
  while (std::regex_search(it, out.cend(), sm, piece)) {
    xs.push_back(std::stod(sm[1]));
    fs.push_back(std::stod(sm[2]));
    it = sm.suffix().first;
  }
  ASSERT_GE(xs.size(), 1u) << out;
  bool found = false;
  for (size_t k = 0; k < xs.size(); ++k)
    if (std::abs(xs[k] - 8.2) <= 1.5 * kVoxel) found = true;
  EXPECT_TRUE(found) << out;
  // Before the step: ae 0.6 × ap 1 = 0.6 mm² -> 1000 mm/min; after: 1.2 mm² -> 500.
  EXPECT_NEAR(feedOf(out, "G1 X20"), 500, 0.06 * 500) << out;
}

TEST(Optimize, BadInputsFailBeforeWriting) {
  TempDir tmp("bad");
  const std::string prog = tmp.write("side.ngc", kSide);
  auto expectUsage = [&](OptimizeJobOptions o, const std::string& what, bool fresh = true) {
    try {
      runOptimizeJob(o);
      ADD_FAILURE() << "no error for " << what;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
      EXPECT_EQ(e.exitCode(), 2);
    }
    if (fresh) {
      EXPECT_FALSE(fs::exists(o.outDir + "/optimized.ngc")) << what;
    }
    EXPECT_FALSE(fs::exists(o.outDir + "/metrics.json")) << what;
  };
  OptimizeJobOptions o = optimizeOptions(tmp, prog);
  o.voxel = 0.2;
  o.chipLoadMm = 0.02;
  {
    OptimizeJobOptions b = o;
    b.minFeed = 2000;
    b.maxFeed = 1000;
    expectUsage(b, "is above --max-feed");
  }
  {
    OptimizeJobOptions b = o;
    b.chipLoadMm = 0;
    b.material = "unobtainium";
    expectUsage(b, "unknown material 'unobtainium'");
  }
  {
    OptimizeJobOptions b = o;
    b.tools = {"flat:6"};  // no flute count
    expectUsage(b, "zero flutes");
  }
  {
    OptimizeJobOptions b = o;
    b.gcodePath =
        tmp.write("nos.ngc", std::regex_replace(std::string(kSide), std::regex("S10000 M3"), "M3"));
    expectUsage(b, "no spindle speed");
  }
  {
    OptimizeJobOptions b = o;
    b.chipLoadMm = 0;
    expectUsage(b, "needs a target");
  }
  {
    // The original would be overwritten.
    OptimizeJobOptions b = o;
    b.gcodePath = tmp.write("optimized.ngc", kSide);
    b.outDir = tmp.path.string();
    expectUsage(b, "overwrite the original", false);
    EXPECT_EQ(readAll(b.gcodePath), kSide);
  }
}

TEST(Optimize, MaterialPresetsAndFile) {
  for (const std::string& n : materialPresetNames()) {
    const Material m = loadMaterial(n);
    EXPECT_GT(m.kc11, 0) << n;
    EXPECT_GT(m.chipLoadMm, 0) << n;
  }
  EXPECT_EQ(loadMaterial("steel-1045").kc11, 1600);
  TempDir tmp("mat");
  const std::string p = tmp.write("m.json", R"({"name": "brass", "kc1_1": 780, "mc": 0.18,
                                               "chip_load_mm": 0.06, "max_power_kw": 3})");
  const Material m = loadMaterial(p);
  EXPECT_EQ(m.name, "brass");
  EXPECT_EQ(m.mc, 0.18);
  EXPECT_EQ(m.maxPowerKw, 3);
  EXPECT_THROW(loadMaterial(tmp.write("bad.json", R"({"mc": 0.2})")), InputError);
}

}  // namespace
}  // namespace voxcam::simulator
