// `voxcam sweep` refusals that need no run: a bad value or key is refused before anything runs
// (one error line naming the variant and the path, exit 2, no output folder), and the
// subcommands' usage errors.
#include <gtest/gtest.h>

#include "tools/sweep_util.h"

using namespace sweep_cli;

TEST(SweepCli, BadValueIsRefusedBeforeAnythingRuns) {
  const fs::path dir = scratch("badvalue");
  write(dir / "bad.json",
        "{\"scene\": " + nlohmann::json((repoRoot() / "scenes/pocket.json").string()).dump() +
            R"(, "vary": {"operations[1].stepover": [2, 3, -1]}})");
  const Result r = runSweepCli({"sweep", (dir / "bad.json").string(), "--out", (dir / "out").string()});
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_EQ(r.err.rfind("voxcam: error: variant 2 (operations[1].stepover=-1): "
                        "operations[1].stepover: expected a number > 0, got -1 (",
                        0),
            0u)
      << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1);
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST(SweepCli, UnknownKeyIsRefusedByItsName) {
  const fs::path dir = scratch("badkey");
  write(dir / "bad.json",
        "{\"scene\": " + nlohmann::json((repoRoot() / "scenes/pocket.json").string()).dump() +
            R"(, "variants": [{"operations[1].stepover": 2}, {"operations[1].stepovr": 3}]})");
  const Result r = runSweepCli(
      {"sweep", (dir / "bad.json").string(), "--out", (dir / "out").string(), "--engine", "slurm"});
  EXPECT_EQ(r.code, 2) << r.err;
  // With sbatch absent the engine is refused first; either way nothing is written.
  EXPECT_TRUE(r.err.find("variant 1 (operations[1].stepovr=3): operations[1].stepovr: unknown "
                         "key") != std::string::npos ||
              r.err.find("sbatch is not on PATH") != std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST(SweepCli, UsageErrors) {
  const fs::path dir = scratch("usage");
  Result r = runSweepCli({"sweep"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("missing SWEEP.json"), std::string::npos) << r.err;
  r = runSweepCli({"sweep", (dir / "x.json").string()});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--out DIR is required"), std::string::npos) << r.err;
  r = runSweepCli({"sweep", "status", dir.string()});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("not a sweep folder"), std::string::npos) << r.err;
  r = runSweepCli({"sweep", "collect", dir.string()});
  EXPECT_EQ(r.code, 2);
  r = runSweepCli({"sweep", "--help"});
  EXPECT_EQ(r.code, 0);
  for (const char* sub : {"task", "status", "collect", "resume"})
    EXPECT_NE(r.out.find(sub), std::string::npos) << sub;
}
