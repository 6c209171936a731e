// The local pool's worker slots: disjoint core shares that cover the allowed cores without
// oversubscribing them, and one GPU per slot from a (faked) device list.
#include <gtest/gtest.h>

#include <set>

#include "tools/sweep/local_engine.h"

using namespace voxcam::sweep;

namespace {

std::vector<int> range(int n, int first = 0) {
  std::vector<int> v;
  for (int i = 0; i < n; ++i) v.push_back(first + i);
  return v;
}

void expectPartition(const std::vector<WorkerSlot>& slots, const std::vector<int>& cpus) {
  std::multiset<int> seen;
  size_t lo = cpus.size(), hi = 0;
  for (const auto& s : slots) {
    seen.insert(s.cpus.begin(), s.cpus.end());
    lo = std::min(lo, s.cpus.size());
    hi = std::max(hi, s.cpus.size());
  }
  EXPECT_EQ(seen, std::multiset<int>(cpus.begin(), cpus.end()));  // each core exactly once
  EXPECT_LE(hi - lo, 1u);                                         // fair shares
  EXPECT_GE(lo, 1u);
}

}  // namespace

TEST(LocalSlots, OnePerCoreWithoutGpus) {
  const auto cpus = range(6, 2);
  const auto slots = assignSlots(cpus, {}, 0);
  ASSERT_EQ(slots.size(), 6u);
  expectPartition(slots, cpus);
  for (const auto& s : slots) EXPECT_FALSE(s.cudaDevices.has_value());
}

TEST(LocalSlots, FewerJobsShareTheCores) {
  const auto cpus = range(16);
  const auto slots = assignSlots(cpus, {}, 3);
  ASSERT_EQ(slots.size(), 3u);
  expectPartition(slots, cpus);
  EXPECT_EQ(slots[0].cpus.size(), 6u);
  EXPECT_EQ(slots[2].cpus.size(), 5u);
}

TEST(LocalSlots, NeverMoreWorkersThanCores) {
  const auto cpus = range(2);
  const auto slots = assignSlots(cpus, {"0", "1", "2"}, 8);
  ASSERT_EQ(slots.size(), 2u);
  expectPartition(slots, cpus);
}

TEST(LocalSlots, OneGpuPerWorkerFromAFakedDeviceList) {
  const auto cpus = range(16);
  const std::vector<std::string> gpus = {"3", "5", "GPU-1f2e", "7"};
  auto slots = assignSlots(cpus, gpus, 0);  // default: one worker per GPU
  ASSERT_EQ(slots.size(), 4u);
  expectPartition(slots, cpus);
  std::set<std::string> given;
  for (const auto& s : slots) {
    ASSERT_TRUE(s.cudaDevices.has_value());
    given.insert(*s.cudaDevices);
    EXPECT_EQ(s.cpus.size(), 4u);
  }
  EXPECT_EQ(given, std::set<std::string>(gpus.begin(), gpus.end()));
  // More workers than GPUs: the extra ones see no GPU at all (CUDA_VISIBLE_DEVICES="").
  slots = assignSlots(cpus, gpus, 6);
  ASSERT_EQ(slots.size(), 6u);
  for (size_t i = 0; i < 4; ++i) EXPECT_EQ(*slots[i].cudaDevices, gpus[i]);
  EXPECT_EQ(*slots[4].cudaDevices, "");
  EXPECT_EQ(*slots[5].cudaDevices, "");
}

TEST(LocalSlots, VisibleGpusFollowCudaVisibleDevices) {
  setenv("CUDA_VISIBLE_DEVICES", "2, 4,,6", 1);
  EXPECT_EQ(visibleGpus(), (std::vector<std::string>{"2", "4", "6"}));
  setenv("CUDA_VISIBLE_DEVICES", "", 1);
  EXPECT_TRUE(visibleGpus().empty());
  unsetenv("CUDA_VISIBLE_DEVICES");
}
