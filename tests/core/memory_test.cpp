#include "core/memory.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "core/errors.h"

namespace voxcam {
namespace {

TEST(Memory, ParseByteSize) {
  EXPECT_EQ(parseByteSize("800000000"), 800000000u);
  EXPECT_EQ(parseByteSize("512M"), 512ull << 20);
  EXPECT_EQ(parseByteSize("4G"), 4ull << 30);
  EXPECT_EQ(parseByteSize("1.5GiB"), 3ull << 29);
  EXPECT_EQ(parseByteSize("64 kb"), 64ull << 10);
  EXPECT_EQ(parseByteSize(" 2t "), 2ull << 40);
  EXPECT_EQ(parseByteSize("100B"), 100u);
  EXPECT_EQ(parseByteSize(".5K"), 512u);
  EXPECT_EQ(parseByteSize("4 G"), 4ull << 30);
  for (const char* bad : {"", "  ", "G", "abc", "-1G", "1e9", "0x10", "4X", "1.5.2G", "0", "0.1",
                          "nan", "inf", "99999999999T", "4 G B"})
    EXPECT_THROW(parseByteSize(bad), UsageError) << "'" << bad << "'";
}

TEST(Memory, BudgetDefaultsToAShareOfPhysicalMemory) {
  setMemoryBudget(0);
  const size_t phys = physicalMemoryBytes();
  ASSERT_GT(phys, size_t(64) << 20);  // any machine running the tests has more than this
  EXPECT_NEAR(double(memoryBudget()) / double(phys), 0.6, 1e-9);
  setMemoryBudget(123456);
  EXPECT_EQ(memoryBudget(), 123456u);
  setMemoryBudget(0);
  EXPECT_NEAR(double(memoryBudget()) / double(phys), 0.6, 1e-9);
}

TEST(Memory, CheckMemoryNamesNeededSizeAndBudget) {
  setMemoryBudget(size_t(14.1 * (1ull << 30)));
  EXPECT_NO_THROW(checkMemory(size_t(14.0 * (1ull << 30)), "x"));
  try {
    checkMemory(size_t(3.2 * (1ull << 30)) * 5, "the stock grid",
                "the largest voxel that fits is 0.12 mm");
    FAIL();
  } catch (const ResourceError& e) {
    EXPECT_STREQ(e.what(),
                 "the stock grid needs 16.00 GiB, more than the memory budget 14.10 GiB "
                 "(--max-memory); the largest voxel that fits is 0.12 mm");
    EXPECT_EQ(e.exitCode(), 2);
  }
  setMemoryBudget(1000);
  try {
    checkMemory(1001, "a grid");
    FAIL();
  } catch (const ResourceError& e) {
    EXPECT_STREQ(e.what(),
                 "a grid needs 1001 B, more than the memory budget 1000 B (--max-memory)");
  }
  setMemoryBudget(0);
}

// Large blocks: 2 MiB aligned, kept when freed and handed out again for a request they fit
// within twice its size; not for one that would waste more, nor for one they cannot hold.
TEST(Memory, LargeBlocksAreAlignedAndReused) {
  const size_t mb = size_t(1) << 20;
  void* a = allocateLarge(40 * mb);
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(a) % (2 * mb), 0u);
  static_cast<char*>(a)[40 * mb - 1] = 1;  // the whole block is usable
  freeLarge(a, 40 * mb);
  void* b = allocateLarge(39 * mb);  // fits within twice: the kept block
  EXPECT_EQ(b, a);
  freeLarge(b, 39 * mb);
  void* c = allocateLarge(10 * mb);  // the 40 MiB block would waste more than half
  EXPECT_NE(c, a);
  void* d = allocateLarge(41 * mb);  // does not fit in it
  EXPECT_NE(d, a);
  static_cast<char*>(d)[41 * mb - 1] = 1;
  freeLarge(c, 10 * mb);
  freeLarge(d, 41 * mb);
  void* e = allocateLarge(100);  // small: plain malloc
  ASSERT_NE(e, nullptr);
  freeLarge(e, 100);
  // A vector with the allocator leaves its elements as the storage holds them and copies as usual.
  std::vector<double, NoInitAllocator<double>> v(3 * mb);
  v[0] = 1;
  v.push_back(2);
  EXPECT_EQ(v.back(), 2);
  const std::vector<double, NoInitAllocator<double>> w(v);
  EXPECT_EQ(w[0], 1);
}

}  // namespace
}  // namespace voxcam
