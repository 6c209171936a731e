#include "core/parallel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <vector>

#include "core/errors.h"

namespace voxcam {
namespace {

TEST(Parallel, ParseBackend) {
  EXPECT_EQ(parseBackend("auto"), Backend::Auto);
  EXPECT_EQ(parseBackend("cpu"), Backend::Cpu);
  EXPECT_EQ(parseBackend("cuda"), Backend::Cuda);
  EXPECT_THROW(parseBackend("gpu"), UsageError);
  EXPECT_THROW(parseBackend(""), UsageError);
  EXPECT_THROW(parseBackend("CPU"), UsageError);
}

TEST(Parallel, BackendNameRoundTrips) {
  for (Backend b : {Backend::Auto, Backend::Cpu, Backend::Cuda})
    EXPECT_EQ(parseBackend(backendName(b)), b);
}

TEST(Parallel, ResolveBackend) {
  EXPECT_EQ(resolveBackend(Backend::Cpu), Backend::Cpu);
  const Backend a = resolveBackend(Backend::Auto);
  EXPECT_EQ(a, cudaAvailable() ? Backend::Cuda : Backend::Cpu);
  if (cudaAvailable()) {
    EXPECT_EQ(resolveBackend(Backend::Cuda), Backend::Cuda);
    EXPECT_FALSE(cudaDeviceName().empty());
  } else {
    EXPECT_THROW(resolveBackend(Backend::Cuda), UsageError);
    EXPECT_TRUE(cudaDeviceName().empty());
  }
  if (!cudaBuilt()) {
    EXPECT_FALSE(cudaAvailable());
  }
}

TEST(Parallel, CpuThreadsPositive) { EXPECT_GE(cpuThreads(), 1); }

TEST(Parallel, ParallelForVisitsEachIndexOnce) {
  for (int64_t n : {int64_t(0), int64_t(7), int64_t(100000)}) {
    std::vector<std::atomic<int>> hits(static_cast<size_t>(n));
    parallelFor(n, [&](int64_t i) { hits[size_t(i)].fetch_add(1); });
    for (int64_t i = 0; i < n; ++i) ASSERT_EQ(hits[size_t(i)].load(), 1) << "n=" << n << " i=" << i;
  }
}

}  // namespace
}  // namespace voxcam
