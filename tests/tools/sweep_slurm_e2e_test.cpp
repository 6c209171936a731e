// `voxcam sweep --engine slurm` through the real sbatch, on the single-node cluster of
// tools/slurm-local (started here when it is not up; ctest's fixture tools.slurm_local_stop
// stops it after the last of these tests). Skips, saying why, only where Slurm cannot start;
// with VOXCAM_REQUIRE_SLURM=1 (CI) that is a failure instead.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "tools/sweep_util.h"

using namespace sweep_cli;
using nlohmann::json;

namespace {

// "" once the cluster answers and SLURM_CONF is set in this process; else why not.
std::string startSlurm() {
  const Result r = sh(quote((repoRoot() / "tools/slurm-local").string()) + " start");
  const std::string prefix = "export SLURM_CONF=";
  if (r.code != 0 || r.out.rfind(prefix, 0) != 0)
    return "tools/slurm-local start failed (exit " + std::to_string(r.code) + "): " + r.err;
  std::string conf = r.out.substr(prefix.size());
  while (!conf.empty() && (conf.back() == '\n' || conf.back() == ' ')) conf.pop_back();
  setenv("SLURM_CONF", conf.c_str(), 1);
  return "";
}

#define REQUIRE_SLURM()                                                               \
  do {                                                                                \
    const std::string why = startSlurm();                                             \
    if (!why.empty()) {                                                               \
      const char* req = std::getenv("VOXCAM_REQUIRE_SLURM");                          \
      if (req && std::string(req) == "1") FAIL() << "Slurm must start here: " << why; \
      GTEST_SKIP() << "Slurm cannot start on this machine: " << why;                  \
    }                                                                                 \
  } while (0)

size_t jobsInQueue() {
  const Result r = sh("squeue -h -t all -o %i");
  return size_t(std::count(r.out.begin(), r.out.end(), '\n'));
}

json sweepStatusJson(const fs::path& dir) {
  const Result r = runSweepCli({"sweep", "status", dir.string(), "--json"});
  EXPECT_EQ(r.code, 0) << r.err;
  return r.code == 0 ? json::parse(r.out) : json();
}

}  // namespace

TEST(SweepSlurm, SameTableAsTheLocalEngineAndOneArraySubmission) {
  REQUIRE_SLURM();
  const fs::path dir = scratch("slurm6");
  const fs::path sweep = sixVariantSweep(dir);
  const Result local =
      runSweepCli({"--quiet", "sweep", sweep.string(), "--out", (dir / "local").string()});
  ASSERT_EQ(local.code, 0) << local.err;
  const Result slurm = runSweepCli(
      {"sweep", sweep.string(), "--out", (dir / "slurm").string(), "--engine", "slurm", "--wait"});
  ASSERT_EQ(slurm.code, 0) << slurm.err << slurm.out;
  EXPECT_NE(slurm.out.find("--array=0-5%2"), std::string::npos) << slurm.out;
  const auto a = comparableTable(dir / "local"), b = comparableTable(dir / "slurm");
  ASSERT_EQ(a.size(), 7u);
  EXPECT_EQ(a, b);
  const auto rows = csv(slurp(dir / "slurm/results.csv"));
  for (size_t i = 1; i < rows.size(); ++i) EXPECT_EQ(rows[i][col(rows[0], "engine")], "slurm");
  // One array for the variants, one collect job after it: never one submission per variant.
  const json engine = json::parse(slurp(dir / "slurm/engine.json"));
  ASSERT_EQ(engine["submissions"].size(), 1u);
  EXPECT_EQ(engine["submissions"][0]["array"], "0-5");
  EXPECT_TRUE(fs::exists(dir / "slurm/logs/collect.out"));  // the collect job ran
  const json best = json::parse(slurp(dir / "slurm/best.json"));
  EXPECT_EQ(best["variant"].get<int>(), fastestPassing(dir / "slurm"));
  EXPECT_EQ(slurp(dir / "slurm/best.ngc"), slurp(dir / "local/best.ngc"));
}

TEST(SweepSlurm, BadValueIsRefusedBeforeSubmission) {
  REQUIRE_SLURM();
  const fs::path dir = scratch("slurmbad");
  write(dir / "bad.json",
        "{\"scene\": " + json((repoRoot() / "scenes/pocket.json").string()).dump() +
            R"(, "vary": {"tools.T2": ["flat:6", "bull:4:3"]}})");
  const size_t before = jobsInQueue();
  const Result r = runSweepCli(
      {"sweep", (dir / "bad.json").string(), "--out", (dir / "out").string(), "--engine", "slurm"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("voxcam: error: variant 1 (tools.T2=\"bull:4:3\"): tools.T2:"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(dir / "out"));
  EXPECT_EQ(jobsInQueue(), before);
}

TEST(SweepSlurm, CancelledTaskShowsAsMissingAndResumeCompletesTheTable) {
  REQUIRE_SLURM();
  const fs::path dir = scratch("slurmcancel");
  // Variant 1 at a fine voxel runs for several seconds: long enough to be cancelled mid-run.
  write(dir / "s.json", "{\"scene\": " + json((repoRoot() / "scenes/pocket.json").string()).dump() +
                            R"(, "variants": [{"simulation.voxel": 0.5}, {"simulation.voxel": 0.15},
                               {"simulation.voxel": 0.6}],
      "render": false, "slurm": {"max_parallel": 1}})");
  const Result sub = runSweepCli(
      {"sweep", (dir / "s.json").string(), "--out", (dir / "out").string(), "--engine", "slurm"});
  ASSERT_EQ(sub.code, 0) << sub.err;
  const json engine = json::parse(slurp(dir / "out/engine.json"));
  const std::string job = engine["submissions"][0]["array_job"].get<std::string>();
  // Wait until variant 1's task is at work (its temporary result folder exists), then cancel it.
  bool started = false;
  for (int i = 0; i < 1200 && !started; ++i) {
    for (const auto& e : fs::directory_iterator(dir / "out/variants"))
      if (e.path().filename().string().rfind(".1.tmp-", 0) == 0) started = true;
    if (!started) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_TRUE(started) << "variant 1 never started";
  ASSERT_EQ(sh("scancel " + job + "_1").code, 0);
  for (int i = 0; i < 1200; ++i) {
    const json st = sweepStatusJson(dir / "out");
    if (st.is_null() || st["active_jobs"].empty()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  json st = sweepStatusJson(dir / "out");
  ASSERT_FALSE(st.is_null());
  EXPECT_EQ(st["variants"][1]["state"], "missing") << st.dump();
  EXPECT_NE(st["variants"][1]["detail"].get<std::string>().find("cancelled"), std::string::npos)
      << st.dump();
  EXPECT_EQ(st["variants"][0]["state"], "pass") << st.dump();
  EXPECT_EQ(st["variants"][2]["state"], "pass") << st.dump();
  EXPECT_FALSE(fs::exists(dir / "out/variants/1"));
  // The collect job ran after the array anyway and lists the missing variant.
  const json results = json::parse(slurp(dir / "out/results.json"));
  EXPECT_EQ(results["counts"]["missing"], 1);
  EXPECT_EQ(results["rows"][1]["status"], "missing");
  const Result c = runSweepCli({"sweep", "collect", (dir / "out").string()});
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.out.find("missing 1"), std::string::npos) << c.out;

  const Result res = runSweepCli({"sweep", "resume", (dir / "out").string(), "--wait"});
  ASSERT_EQ(res.code, 0) << res.err << res.out;
  EXPECT_NE(res.out.find("--array=1%1"), std::string::npos) << res.out;  // only the missing one
  st = sweepStatusJson(dir / "out");
  for (int k = 0; k < 3; ++k) EXPECT_EQ(st["variants"][k]["state"], "pass") << k;
  const json again = json::parse(slurp(dir / "out/results.json"));
  EXPECT_EQ(again["counts"]["missing"], 0);
  EXPECT_EQ(again["counts"]["pass"], 3);
}
