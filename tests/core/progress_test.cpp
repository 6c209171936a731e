#include "core/progress.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "core/errors.h"

namespace voxcam {
namespace {

// Runs f with stderr (fd 2) redirected into a temporary file and returns what was written.
template <typename F>
std::string captureStderr(F&& f) {
  std::fflush(stderr);
  FILE* tmp = std::tmpfile();
  const int saved = dup(2);
  dup2(fileno(tmp), 2);
  f();
  std::fflush(stderr);
  dup2(saved, 2);
  close(saved);
  std::string out;
  std::rewind(tmp);
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, tmp)) > 0) out.append(buf, n);
  std::fclose(tmp);
  return out;
}

class ProgressTest : public ::testing::Test {
 protected:
  void SetUp() override { saved_ = progressMode(); }
  void TearDown() override {
    setProgressMode(saved_);
    resetCancel();
  }
  ProgressMode saved_ = ProgressMode::Auto;
};

TEST_F(ProgressTest, LinesModeWritesFinalLine) {
  setProgressMode(ProgressMode::Lines);
  const std::string err = captureStderr([] {
    Progress p("voxelize", 200);
    for (int i = 0; i < 100; ++i) p.tick();
    p.finish();
  });
  // Short work: no periodic line (5 s interval), one line at finish, at 100 %.
  EXPECT_EQ(err.rfind("voxcam: voxelize 100% (", 0), 0u) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_NE(err.find(" s)\n"), std::string::npos) << err;
}

TEST_F(ProgressTest, BarModeDrawsBar) {
  setProgressMode(ProgressMode::Bar);
  const std::string err = captureStderr([] {
    Progress p("cut", 10);
    p.set(10);
  });  // the destructor finishes
  EXPECT_NE(err.find("\rcut [##############################] 100% "), std::string::npos) << err;
  EXPECT_EQ(err.back(), '\n');
}

TEST_F(ProgressTest, QuietWritesNothing) {
  setProgressMode(ProgressMode::Quiet);
  const std::string err = captureStderr([] {
    Progress p("quiet", 1000);
    for (int i = 0; i < 1000; ++i) p.tick();
    p.finish();
  });
  EXPECT_TRUE(err.empty()) << err;
}

TEST_F(ProgressTest, FinishPrintsOnce) {
  setProgressMode(ProgressMode::Lines);
  const std::string err = captureStderr([] {
    Progress p("once", 1);
    p.finish();
    p.finish();
  });
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
}

TEST_F(ProgressTest, TickAfterCancelThrows) {
  setProgressMode(ProgressMode::Quiet);
  Progress p("cancel", 10);
  p.tick();
  requestCancel();
  EXPECT_TRUE(cancelRequested());
  EXPECT_THROW(p.tick(), CancelledError);
  EXPECT_FALSE(p.step());
  EXPECT_THROW(p.check(), CancelledError);
  resetCancel();
  EXPECT_FALSE(cancelRequested());
  EXPECT_NO_THROW(p.tick());
}

TEST_F(ProgressTest, ConcurrentTicksCountEverything) {
  setProgressMode(ProgressMode::Lines);
  std::string err = captureStderr([] {
    Progress p("threads", 40000);
    std::vector<std::thread> ts;
    for (int t = 0; t < 4; ++t)
      ts.emplace_back([&p] {
        for (int i = 0; i < 10000; ++i) p.tick();
      });
    for (auto& t : ts) t.join();
    p.finish();
  });
  EXPECT_EQ(err.rfind("voxcam: threads 100% (", 0), 0u) << err;
}

TEST_F(ProgressTest, CancelledFinishSaysInterrupted) {
  setProgressMode(ProgressMode::Lines);
  const std::string err = captureStderr([] {
    try {
      Progress p("long", 100);
      p.tick(40);
      requestCancel();
      p.tick();
    } catch (const CancelledError&) {
    }
  });
  EXPECT_NE(err.find("voxcam: long 40% ("), std::string::npos) << err;
  EXPECT_NE(err.find("interrupted"), std::string::npos) << err;
}

}  // namespace
}  // namespace voxcam
