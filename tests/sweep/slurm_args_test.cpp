// The Slurm engine's pieces that need no cluster: array specs, sbatch arguments (one array, one
// dependent collect job), --slurm-opt words and squeue/sacct output.
#include <gtest/gtest.h>

#include <algorithm>

#include "core/errors.h"
#include "sweep/sweep_test_util.h"
#include "tools/sweep/slurm_engine.h"

using namespace voxcam::sweep;

namespace {

bool has(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

}  // namespace

TEST(SlurmArgs, ArraySpecs) {
  EXPECT_EQ(arraySpec({0, 1, 2, 3, 4, 5}, 0), "0-5");
  EXPECT_EQ(arraySpec({0, 1, 2, 3, 4, 5}, 3), "0-5%3");
  EXPECT_EQ(arraySpec({1, 4, 5, 6, 9}, 0), "1,4-6,9");
  EXPECT_EQ(arraySpec({7}, 2), "7%2");
}

TEST(SlurmArgs, OneArrayAndADependentCollectJob) {
  Sweep s;
  s.name = "pocket";
  s.slurm.partition = "cpu";
  s.slurm.time = "00:10:00";
  s.slurm.mem = "4G";
  s.slurm.account = "cam";
  s.slurm.gres = "gpu:1";
  s.slurm.cpusPerTask = 4;
  const SweepDir d{"/data/sw"};
  const auto a = arrayArgs(s, d, "0-5%2", {"--qos=long"});
  for (const char* want : {"--array=0-5%2", "--partition=cpu", "--time=00:10:00", "--mem=4G",
                           "--account=cam", "--gres=gpu:1", "--cpus-per-task=4",
                           "--error=/data/sw/logs/%a.err", "--qos=long", "--parsable"})
    EXPECT_TRUE(has(a, want)) << want;
  EXPECT_EQ(a.back(), "/data/sw/slurm/task.sh");
  // --slurm-opt comes after the sweep file's options: sbatch takes the last one given.
  EXPECT_GT(std::find(a.begin(), a.end(), "--qos=long") - a.begin(),
            std::find(a.begin(), a.end(), "--partition=cpu") - a.begin());
  const auto c = collectArgs(s, d, "812");
  EXPECT_TRUE(has(c, "--dependency=afterany:812"));
  EXPECT_TRUE(has(c, "--partition=cpu"));
  EXPECT_FALSE(has(c, "--gres=gpu:1"));  // collecting needs no GPU
  EXPECT_EQ(c.back(), "/data/sw/slurm/collect.sh");
}

TEST(SlurmArgs, SplitsOptionWordsAsAShellWould) {
  EXPECT_EQ(splitWords("--qos=long  -p 'gpu a' --comment=\"x \\\"y\\\"\""),
            (std::vector<std::string>{"--qos=long", "-p", "gpu a", "--comment=x \"y\""}));
  EXPECT_TRUE(splitWords("  ").empty());
  EXPECT_THROW(splitWords("--comment='open"), voxcam::UsageError);
}

TEST(SlurmArgs, ParsesSqueueAndSacct) {
  const auto q = parseSqueue(
      "12|0|CANCELLED|None\n12|3|RUNNING|None\n12|4|PENDING|JobArrayTaskLimit\n13|N/A|PENDING|"
      "Dependency\n");
  ASSERT_EQ(q.size(), 4u);
  EXPECT_EQ(q[0].job, "12");
  EXPECT_EQ(q[0].arrayTask, 0);
  EXPECT_EQ(q[0].state, "CANCELLED");
  EXPECT_EQ(q[2].reason, "JobArrayTaskLimit");
  EXPECT_EQ(q[3].arrayTask, -1);
  EXPECT_TRUE(activeState(q[1].state));
  EXPECT_FALSE(activeState(q[0].state));
  const auto a = parseSqueue("40_2|CANCELLED by 0\n40_[3-5]|PENDING\n41|COMPLETED\n");
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a[0].job, "40");
  EXPECT_EQ(a[0].arrayTask, 2);
  EXPECT_EQ(a[0].state, "CANCELLED");
  EXPECT_EQ(a[1].job, "41");
}
