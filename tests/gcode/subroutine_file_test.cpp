// Subroutine files: o<name> call runs name.ngc from the program's folder or a
// --subroutine-path folder (LinuxCNC's SUBROUTINE_PATH), returns to the caller's next line,
// nests, and names the file and line of a failure inside it.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/errors.h"
#include "gcode/interpreter.h"

namespace fs = std::filesystem;
using namespace voxcam;
using namespace voxcam::gcode;

namespace {

struct Dir {
  fs::path path;
  Dir() {
    path = fs::temp_directory_path() /
           ("voxcam-subfile-" +
            std::to_string(std::chrono::steady_clock::now().time_since_epoch().count()));
    fs::create_directories(path);
  }
  ~Dir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(path / name) << text;
    return (path / name).string();
  }
};

InterpreterOptions quiet() {
  InterpreterOptions o;
  o.onWarning = [](const Diagnostic&) {};
  return o;
}

}  // namespace

TEST(SubroutineFile, CallRunsTheFileBesideTheProgramAndReturns) {
  Dir d;
  d.write("square.ngc",
          "(a square of side #1 from the current point)\n"
          "o<square> sub\n"
          "G91 G1 X#1\n"
          "Y#1\n"
          "X[-#1]\n"
          "Y[-#1]\n"
          "G90\n"
          "o<square> endsub\n"
          "M2\n");
  const std::string main = d.write("main.ngc",
                                   "G21 G90 F100\n"
                                   "G0 X5 Y5 Z0\n"
                                   "o<square> call [10]\n"
                                   "G0 X0 Y0\n"
                                   "o<Square> call [2]\n"
                                   "M2\n");
  const MoveList m = interpretFile(main, quiet());
  ASSERT_EQ(m.size(), 1u + 4 + 1 + 4);
  EXPECT_EQ(m[1].line, 3);  // the sub file's own line numbers
  EXPECT_EQ(m[1].to, Vec4d(15, 5, 0, 0));
  EXPECT_EQ(m[4].to, Vec4d(5, 5, 0, 0));
  EXPECT_EQ(m[5].line, 4);  // back in main.ngc: the line after the call
  EXPECT_EQ(m[5].to, Vec4d(0, 0, 0, 0));
  EXPECT_EQ(m[6].to, Vec4d(2, 0, 0, 0));  // o<Square>: names are case-insensitive
}

TEST(SubroutineFile, SubroutinePathIsSearchedAfterTheProgramsFolderAndFilesNest) {
  Dir prog, lib;
  lib.write("outer.ngc", "o<outer> sub\nG1 X#1\no<inner> call [#1 + 1]\no<outer> endsub\n");
  lib.write("inner.ngc", "o<inner> sub\nG1 Y#1\no<inner> endsub\n");
  const std::string main =
      prog.write("p.ngc", "G21 G90 F100\nG0 X0 Y0 Z0\no<outer> call [3]\nG1 Z-1\nM2\n");
  InterpreterOptions o = quiet();
  EXPECT_THROW(interpretFile(main, o), InputError);  // not in the program's folder
  o.subroutinePath = {lib.path.string()};
  const MoveList m = interpretFile(main, o);
  ASSERT_EQ(m.size(), 4u);
  EXPECT_EQ(m[1].to, Vec4d(3, 0, 0, 0));
  EXPECT_EQ(m[2].to, Vec4d(3, 4, 0, 0));
  EXPECT_EQ(m[3].to, Vec4d(3, 4, -1, 0));
  EXPECT_EQ(m[3].line, 4);
}

TEST(SubroutineFile, UnknownSubroutineSaysWhereItLooked) {
  Dir d;
  const std::string main = d.write("m.ngc", "G21\no<nowhere> call\nM2\n");
  try {
    interpretFile(main, quiet());
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.location().line, 2);
    EXPECT_EQ(e.location().file, main);
    EXPECT_NE(std::string(e.what()).find("nowhere.ngc"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--subroutine-path"), std::string::npos) << e.what();
  }
}

TEST(SubroutineFile, ErrorInsideTheFileNamesItsPathAndLine) {
  Dir d;
  const std::string sub = d.write("bad.ngc", "o<bad> sub\nG1 X1\nG2 X5 Y0\no<bad> endsub\n");
  const std::string main = d.write("m.ngc", "G21 F100\nG0 X0 Y0\no<bad> call\nM2\n");
  try {
    interpretFile(main, quiet());
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.location().file, sub);
    EXPECT_EQ(e.location().line, 3) << e.what();
  }
  // A file without the subroutine it is named for.
  d.write("empty.ngc", "(nothing here)\nM2\n");
  const std::string m2 = d.write("m2.ngc", "G21\no<empty> call\nM2\n");
  EXPECT_THROW(interpretFile(m2, quiet()), InputError);
}
