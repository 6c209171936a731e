// `voxcam sweep` on the local engine with the real CLI: a 6-variant sweep of the pocket scene
// (results table, best = the fastest variant that passes, best.ngc = its program), the GPU
// assignment of the worker pool with a faked device list, and a killed task resumed.
#include <gtest/gtest.h>

#include <csignal>
#include <sstream>
#include <thread>

#include "tools/sweep_util.h"

using namespace sweep_cli;
using nlohmann::json;

TEST(SweepE2e, LocalSixVariantsBestIsTheFastestThatPasses) {
  const fs::path dir = scratch("local6");
  const Result r =
      runSweepCli({"--quiet", "sweep", sixVariantSweep(dir).string(), "--out", (dir / "out").string()});
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const auto table = csv(slurp(dir / "out/results.csv"));
  ASSERT_EQ(table.size(), 7u);
  const size_t st = col(table[0], "status"), scallop = col(table[0], "scallop.max_mm"),
               tool = col(table[0], "tools.T2"), engine = col(table[0], "engine");
  ASSERT_LT(scallop, table[0].size());
  int pass = 0;
  for (size_t i = 1; i < table.size(); ++i) {
    // The flat end mills pass; a 6 mm ball at 2-3 mm stepover leaves ~0.17-0.4 mm scallops.
    const bool ball = table[i][tool].rfind("ball", 0) == 0;
    EXPECT_EQ(table[i][st], ball ? "fail" : "pass") << i;
    if (ball) {
      EXPECT_GT(std::stod(table[i][scallop]), 0.1) << i;
    }
    pass += table[i][st] == "pass";
    EXPECT_EQ(table[i][engine], "local");
  }
  EXPECT_EQ(pass, 4);
  const json best = json::parse(slurp(dir / "out/best.json"));
  ASSERT_EQ(best["variant"].get<int>(), fastestPassing(dir / "out"));
  const std::string prog = best["program"].get<std::string>();
  EXPECT_EQ(slurp(dir / "out/best.ngc"), slurp(dir / "out" / prog));
  EXPECT_FALSE(slurp(dir / "out/best.ngc").empty());
  EXPECT_NE(slurp(dir / "out/report.html").find("best ("), std::string::npos);
}

TEST(SweepE2e, EachWorkerGetsOneGpuOfAFakedDeviceList) {
  const fs::path dir = scratch("gpus");
  write(dir / "s.json",
        "{\"scene\": " + json((repoRoot() / "scenes/pocket.json").string()).dump() + R"(,
      "vary": {"operations[1].stepover": [2, 3, 4, 5]},
      "set": {"simulation.voxel": 1.0}, "render": false})");
  const Result r = runSweepCli({"--quiet", "sweep", (dir / "s.json").string(), "--out",
                           (dir / "out").string(), "--jobs", "2"},
                          "CUDA_VISIBLE_DEVICES=3,5");
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  std::set<std::string> gpus;
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  for (int k = 0; k < 4; ++k) {
    const json task = json::parse(slurp(dir / "out/variants" / std::to_string(k) / "task.json"));
    gpus.insert(task["cuda_visible_devices"].get<std::string>());
    // Two workers share the cores: each has half (at least one).
    const int omp = std::stoi(task["omp_num_threads"].get<std::string>());
    EXPECT_GE(omp, int(std::max(1u, cores / 2))) << k;
    EXPECT_LE(omp, int(std::max(1u, (cores + 1) / 2))) << k;
  }
  EXPECT_EQ(gpus, (std::set<std::string>{"3", "5"}));
}

TEST(SweepE2e, ProgramsAgainstOnePartKeepsTheFastestCleanProgram) {
  const fs::path dir = scratch("programs");
  const std::string gouging = slurp(repoRoot() / "scenes/gouge_demo.ngc");
  // The same facing without the plunge (line 17) and with the right tool length (line 20).
  std::string clean;
  std::istringstream in(gouging);
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (n >= 16 && n <= 18) continue;
    clean += (n == 20 ? std::string("G1 Z10.003 F300") : line) + "\n";
  }
  std::string slow = clean;
  for (size_t p; (p = slow.find("F1200")) != std::string::npos;) slow.replace(p, 5, "F600");
  write(dir / "clean.ngc", clean);
  write(dir / "slow.ngc", slow);
  write(dir / "s.json",
        "{\"scene\": " + json((repoRoot() / "scenes/gouge_demo.json").string()).dump() +
            ", \"programs\": [" + json((repoRoot() / "scenes/gouge_demo.ngc").string()).dump() +
            ", \"slow.ngc\", \"clean.ngc\"], \"render\": false}");
  const Result r =
      runSweepCli({"--quiet", "sweep", (dir / "s.json").string(), "--out", (dir / "out").string()});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto table = csv(slurp(dir / "out/results.csv"));
  ASSERT_EQ(table.size(), 4u);
  const size_t st = col(table[0], "status"), gouge = col(table[0], "gouge.max_depth_mm");
  EXPECT_EQ(table[1][st], "fail");
  EXPECT_NEAR(std::stod(table[1][gouge]), 0.197, 0.01);  // the short tool length: 0.2 mm - 3 µm
  EXPECT_EQ(table[2][st], "pass");
  EXPECT_EQ(table[3][st], "pass");
  const json best = json::parse(slurp(dir / "out/best.json"));
  EXPECT_EQ(best["variant"], 2);
  EXPECT_EQ(slurp(dir / "out/best.ngc"), clean);
}

TEST(SweepE2e, KilledWorkerShowsAsMissingAndResumeCompletesTheTable) {
  const fs::path dir = scratch("killed");
  // Variant 1 at a fine voxel runs for seconds: long enough to be killed mid-run.
  write(dir / "s.json", "{\"scene\": " + json((repoRoot() / "scenes/pocket.json").string()).dump() +
                            R"(, "variants": [{"simulation.voxel": 0.6}, {"simulation.voxel": 0.15},
                               {"simulation.voxel": 0.6}], "render": false})");
  const fs::path out = dir / "out";
  std::string cmd = "(";  // piece by piece: GCC 12 -Wrestrict on "(" + string (PR 105329)
  cmd += quote(VOXCAM_EXE) + " --quiet sweep " +
                          quote((dir / "s.json").string()) + " --out " + quote(out.string()) +
                          " --jobs 1 >/dev/null 2>&1; echo $? > " + quote((dir / "rc").string()) +
                          ") &";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  // The worker's temporary result folder is named for its pid: kill it there.
  pid_t worker = 0;
  for (int i = 0; i < 1200 && !worker; ++i) {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(out / "variants", ec)) {
      const std::string n = e.path().filename().string();
      if (n.rfind(".1.tmp-", 0) == 0) worker = std::stoi(n.substr(n.rfind('-') + 1));
    }
    if (!worker) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_GT(worker, 0) << "variant 1 never started";
  kill(worker, SIGKILL);
  for (int i = 0; i < 1200 && !fs::exists(dir / "rc"); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(slurp(dir / "rc"), "1\n");  // finished with a variant missing
  const Result st = runSweepCli({"sweep", "status", out.string(), "--json"});
  ASSERT_EQ(st.code, 0) << st.err;
  const json s = json::parse(st.out);
  EXPECT_EQ(s["variants"][1]["state"], "missing") << s.dump();
  EXPECT_NE(s["variants"][1]["detail"].get<std::string>().find("stopped (signal 9)"),
            std::string::npos)
      << s.dump();
  EXPECT_EQ(s["variants"][0]["state"], "pass");
  EXPECT_EQ(s["variants"][2]["state"], "pass");
  EXPECT_EQ(json::parse(slurp(out / "results.json"))["rows"][1]["status"], "missing");

  const Result res = runSweepCli({"--quiet", "sweep", "resume", out.string()});
  ASSERT_EQ(res.code, 0) << res.err;
  const json again = json::parse(slurp(out / "results.json"));
  EXPECT_EQ(again["counts"]["missing"], 0);
  EXPECT_EQ(again["counts"]["pass"], 3);
  for (const auto& e : fs::directory_iterator(out / "variants"))
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
}
