// core/file_io.h: outputs never left half-written, write errors never silent, wrong kinds of
// output path are bad input (issue 23, items 4 and 7).
#include "core/file_io.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/errors.h"
#include "tests/common/files.h"

namespace fs = std::filesystem;
using namespace voxcam;

namespace {

struct Scratch {
  fs::path dir;
  Scratch() {
    dir = fs::temp_directory_path() /
          ("voxcam_file_io_" + std::to_string(::getpid()) + "_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  size_t entries() const {
    return size_t(std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
  }
};

using ::voxcam::tests::slurp;

bool fullDeviceWorks() {
  // /dev/full: every write fails with ENOSPC (Linux). Skip where the node is missing.
  return fs::is_character_file("/dev/full");
}

}  // namespace

TEST(FileIo, WritesARegularFileThroughATemporary) {
  Scratch s;
  const std::string p = (s.dir / "out.txt").string();
  writeFileAtomic(
      p, [](std::ostream& o) { o << "hello\n"; }, "test file");
  EXPECT_EQ(slurp(p), "hello\n");
  EXPECT_EQ(s.entries(), 1u) << "the temporary is gone";
  // Replacing an existing file.
  writeFileAtomic(p, "x", 1, "test file");
  EXPECT_EQ(slurp(p), "x");
  EXPECT_EQ(s.entries(), 1u);
}

TEST(FileIo, AFailingWriterLeavesNothing) {
  Scratch s;
  const std::string p = (s.dir / "out.txt").string();
  EXPECT_THROW(writeFileAtomic(
                   p,
                   [](std::ostream& o) {
                     o << "partial";
                     throw InputError("bad input halfway");
                   },
                   "test file"),
               InputError);
  EXPECT_EQ(s.entries(), 0u);
}

TEST(FileIo, AFolderWhereAFileGoesIsBadInput) {
  Scratch s;
  fs::create_directories(s.dir / "d");
  try {
    writeFileAtomic((s.dir / "d").string(), "x", 1, "program");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("program path is a folder"), std::string::npos)
        << e.what();
    EXPECT_EQ(e.exitCode(), 2);
  }
  EXPECT_THROW(writeFileAtomic((s.dir / "missing" / "f.txt").string(), "x", 1), InputError);
  EXPECT_THROW(checkOutputFilePath((s.dir / "d").string(), "-o"), InputError);
  EXPECT_NO_THROW(checkOutputFilePath((s.dir / "new.ngc").string(), "-o"));
  EXPECT_NO_THROW(checkOutputFilePath("-", "--jsonl"));
}

TEST(FileIo, ADeviceIsWrittenInPlaceNeverReplaced) {
  // A rename onto /dev/null would replace the device node (we run as root in CI).
  writeFileAtomic("/dev/null", "abc", 3, "test output");
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
  if (!fullDeviceWorks()) GTEST_SKIP() << "no /dev/full";
  try {
    writeFileAtomic("/dev/full", std::string(1 << 16, 'x').data(), 1 << 16, "moves file");
    FAIL() << "a write to /dev/full succeeded";
  } catch (const ResourceError& e) {
    EXPECT_NE(std::string(e.what()).find("error writing moves file"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("No space left"), std::string::npos) << e.what();
    EXPECT_EQ(e.exitCode(), 2);
  }
  EXPECT_TRUE(fs::is_character_file("/dev/full"));
  EXPECT_FALSE(fs::exists("/dev/full.tmp" + std::to_string(::getpid())));
}

TEST(FileIo, OutputFolders) {
  Scratch s;
  const fs::path file = s.dir / "f";
  std::ofstream(file) << "x";
  try {
    ensureOutputDir(file.string(), "--out folder");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--out folder exists and is not a folder"),
              std::string::npos)
        << e.what();
  }
  // A parent that is a file is named.
  try {
    ensureOutputDir((file / "sub" / "deeper").string(), "--out folder");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(file.string() + " is not a folder"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(checkOutputDirPath(file.string(), "--out"), InputError);
  EXPECT_THROW(checkOutputDirPath((file / "sub").string(), "--out"), InputError);
  EXPECT_NO_THROW(checkOutputDirPath((s.dir / "new" / "deeper").string(), "--out"));
  ensureOutputDir((s.dir / "new" / "deeper").string());
  EXPECT_TRUE(fs::is_directory(s.dir / "new" / "deeper"));
  ensureOutputDir((s.dir / "new" / "deeper").string());  // existing: fine
}
