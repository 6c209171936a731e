// The voxcam CLI shell: help, version, error lines and exit codes of INTERFACES.md; run's stage
// times (timing_s and its steps, --progress lines).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "tests/common/files.h"

namespace {

struct Result {
  int code = -1;
  std::string out, err;
};

using ::voxcam::tests::slurp;

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// Runs voxcam with `args` (each shell-quoted), capturing stdout, stderr and the exit code.
Result voxcam(const std::vector<std::string>& args) {
  static int counter = 0;
  const std::string base = ::testing::TempDir() + "voxcam_cli_" + std::to_string(getpid()) + "_" +
                           std::to_string(counter++);
  std::string cmd = quote(VOXCAM_EXE);
  for (const auto& a : args) {  // piecewise: GCC 12 -Wrestrict on " " + string (PR 105329)
    cmd += ' ';
    cmd += quote(a);
  }
  cmd += " >" + quote(base + ".out") + " 2>" + quote(base + ".err") + " </dev/null";
  const int st = std::system(cmd.c_str());
  Result r;
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  r.out = slurp(base + ".out");
  r.err = slurp(base + ".err");
  std::remove((base + ".out").c_str());
  std::remove((base + ".err").c_str());
  return r;
}

int countLines(const std::string& s) { return int(std::count(s.begin(), s.end(), '\n')); }

// stderr is exactly one line "voxcam: error: ..." ending in a newline.
void expectOneErrorLine(const Result& r) {
  EXPECT_EQ(r.err.rfind("voxcam: error: ", 0), 0u) << r.err;
  EXPECT_EQ(countLines(r.err), 1) << r.err;
}

TEST(Cli, HelpAndVersion) {
  Result r = voxcam({"--help"});
  EXPECT_EQ(r.code, 0) << r.err;
  for (const char* sub : {"gcode", "plan", "relief", "simulate", "verify", "run", "render",
                          "report", "mesh", "tool", "--quiet", "--progress", "--max-memory",
                          "--backend", "--version"})
    EXPECT_NE(r.out.find(sub), std::string::npos) << sub;
  EXPECT_TRUE(r.err.empty()) << r.err;

  r = voxcam({"--version"});
  EXPECT_EQ(r.code, 0);
  EXPECT_EQ(r.out.rfind("voxcam " VOXCAM_VERSION, 0), 0u) << r.out;
  EXPECT_NE(r.out.find("CUDA"), std::string::npos) << r.out;
}

TEST(Cli, EverySubcommandHasHelpListingItsOptions) {
  const std::vector<std::pair<std::vector<std::string>, std::vector<std::string>>> cases = {
      {{"gcode", "moves"}, {"FILE", "--units-in", "--jsonl"}},
      {{"plan"},
       {"--part", "--voxel", "--finish", "--stepover", "--rough", "--stepdown", "--allowance",
        "--blank", "--angle", "--safe-z", "-o"}},
      {{"relief"},
       {"--image", "--width", "--depth", "--tool", "--stepover", "--cylinder-radius", "--smooth",
        "--wrap", "--part-out", "-o", "--height", "--invert", "--full-wrap"}},
      {{"simulate"}, {"--gcode", "--blank", "--tool", "--voxel", "--out", "--engagement"}},
      {{"optimize"},
       {"--gcode", "--blank", "--tool", "--machine", "--voxel", "--chip-load", "--mrr",
        "--material", "--min-feed", "--max-feed", "--air-feed", "--out"}},
      {{"verify"},
       {"--gcode", "--part", "--blank", "--tool", "--voxel", "--spec", "--out", "--no-render"}},
      {{"run"}, {"SCENE", "--out"}},
      {{"render"},
       {"DIR", "--stock", "--part", "--gcode", "--view", "--size", "--color", "--tolerance",
        "--ghost", "--toolpath", "-o"}},
      {{"report"}, {"DIR", "--dir", "--views", "--size", "--closeups", "-o"}},
      {{"mesh", "check"}, {"PART", "--repair", "-o"}},
      {{"tool", "describe"}, {"TOOL"}},
      {{"gcode"}, {"moves"}},
      {{"mesh"}, {"check"}},
      {{"tool"}, {"describe"}},
  };
  for (const auto& [cmd, opts] : cases) {
    auto args = cmd;
    args.push_back("--help");
    const Result r = voxcam(args);
    EXPECT_EQ(r.code, 0) << cmd[0] << " " << r.err;
    for (const auto& o : opts) EXPECT_NE(r.out.find(o), std::string::npos) << cmd[0] << ": " << o;
  }
}

TEST(Cli, UnknownSubcommandOrOptionIsUsageError) {
  Result r = voxcam({"frobnicate"});
  EXPECT_EQ(r.code, 2);
  expectOneErrorLine(r);
  r = voxcam({"simulate", "--frobnicate", "3"});
  EXPECT_EQ(r.code, 2);
  expectOneErrorLine(r);
  r = voxcam({"--no-such-global"});
  EXPECT_EQ(r.code, 2);
  expectOneErrorLine(r);
}

TEST(Cli, MissingSubcommandOrRequiredOptionIsUsageError) {
  Result r = voxcam({});
  EXPECT_EQ(r.code, 2);
  expectOneErrorLine(r);
  r = voxcam({"gcode"});
  EXPECT_EQ(r.code, 2);
  expectOneErrorLine(r);
  r = voxcam({"simulate", "--gcode", "a.ngc"});  // --blank, --tool, --voxel, --out missing
  EXPECT_EQ(r.code, 2);
  expectOneErrorLine(r);
  r = voxcam({"plan", "--part", "p.stl", "--voxel", "-1", "--finish", "ball:6", "--stepover",
              "1", "-o", "x.ngc"});
  EXPECT_EQ(r.code, 2);
  expectOneErrorLine(r);
  r = voxcam({"gcode", "moves", "a.ngc", "--units-in", "furlong", "--jsonl", "o.jsonl"});
  EXPECT_EQ(r.code, 2);
  expectOneErrorLine(r);
}

// Commands land one issue at a time: every command that still says "not implemented" must say
// it in the agreed form and exit 2, without writing anything to stdout.
TEST(Cli, NotImplementedCommandsExit2) {
  const std::vector<std::vector<std::string>> cmds = {
      {"plan", "--part", "/nonexistent/p.stl", "--voxel", "0.1", "--finish", "ball:6",
       "--stepover", "1", "-o", "/nonexistent/o.ngc"},
      {"relief", "--image", "/nonexistent/i.png", "--width", "10", "--depth", "1", "--tool",
       "ball:1", "--stepover", "0.2", "-o", "/nonexistent/o.ngc"},
      {"simulate", "--gcode", "/nonexistent/a.ngc", "--blank", "box:0,0,0,1,1,1", "--tool",
       "ball:6", "--voxel", "0.1", "--out", "/nonexistent/out"},
      {"verify", "--gcode", "/nonexistent/a.ngc", "--part", "/nonexistent/p.stl", "--blank",
       "box:0,0,0,1,1,1", "--tool", "ball:6", "--voxel", "0.1", "--out", "/nonexistent/out"},
      {"run", "/nonexistent/scene.json"},
  };
  int notImplemented = 0;
  for (const auto& c : cmds) {
    const Result r = voxcam(c);
    if (r.err.find("not implemented") == std::string::npos) continue;
    ++notImplemented;
    EXPECT_EQ(r.code, 2) << c[0];
    expectOneErrorLine(r);
    EXPECT_NE(r.err.find("voxcam: error: '" + c[0] + "' is not implemented yet (issue "),
              std::string::npos)
        << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
  }
  if (notImplemented == 0) GTEST_SKIP() << "every command is implemented";
}

TEST(Cli, ToolDescribe) {
  Result r = voxcam({"tool", "describe", "ball:6"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("kind: ball"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\nradius: 3 mm\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\ndiameter: 6 mm\n"), std::string::npos) << r.out;

  r = voxcam({"tool", "describe", "flat:10"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("\nradius: 5 mm\n"), std::string::npos) << r.out;

  // Corner radius 4 > D/2 = 3: impossible.
  r = voxcam({"tool", "describe", "bull:6:4"});
  EXPECT_EQ(r.code, 2) << r.out;
  expectOneErrorLine(r);
  r = voxcam({"tool", "describe", "spoon:6"});
  EXPECT_EQ(r.code, 2);
  expectOneErrorLine(r);
}

TEST(Cli, GlobalOptions) {
  Result r = voxcam({"--max-memory", "garbage", "tool", "describe", "ball:6"});
  EXPECT_EQ(r.code, 2);
  expectOneErrorLine(r);
  EXPECT_NE(r.err.find("garbage"), std::string::npos) << r.err;

  r = voxcam({"--max-memory", "2G", "--progress", "lines", "--quiet", "tool", "describe", "ball:6"});
  EXPECT_EQ(r.code, 0) << r.err;
  // Global options may also follow the subcommand.
  r = voxcam({"tool", "describe", "ball:6", "--backend", "cpu"});
  EXPECT_EQ(r.code, 0) << r.err;

  r = voxcam({"--progress", "sometimes", "tool", "describe", "ball:6"});
  EXPECT_EQ(r.code, 2);
  expectOneErrorLine(r);
  r = voxcam({"--backend", "gpu", "tool", "describe", "ball:6"});
  EXPECT_EQ(r.code, 2);
  expectOneErrorLine(r);
}

TEST(Cli, MeshCheckMissingFileIsBadInput) {
  const Result r = voxcam({"mesh", "check", "/nonexistent/part.stl"});
  EXPECT_EQ(r.code, 2);
  expectOneErrorLine(r);
  EXPECT_NE(r.err.find("/nonexistent/part.stl"), std::string::npos) << r.err;
}

// A unit tetrahedron as ASCII STL; `faces` picks and orders the faces (outward when unchanged).
std::string writeTetra(const std::string& name, const std::vector<std::vector<int>>& faces) {
  const double v[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const std::string path = ::testing::TempDir() + name + "_" + std::to_string(getpid()) + ".stl";
  std::ofstream f(path);
  f << "solid t\n";
  for (const auto& t : faces) {
    f << " facet normal 0 0 0\n  outer loop\n";
    for (int k : t) f << "   vertex " << v[k][0] << " " << v[k][1] << " " << v[k][2] << "\n";
    f << "  endloop\n endfacet\n";
  }
  f << "endsolid t\n";
  return path;
}

TEST(Cli, MeshCheckValidInvalidAndRepair) {
  const std::vector<std::vector<int>> good = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  const std::string ok = writeTetra("tetra_ok", good);
  Result r = voxcam({"mesh", "check", ok});
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
  EXPECT_FALSE(r.out.empty());

  const std::string open = writeTetra("tetra_open", {good[0], good[1], good[2]});
  r = voxcam({"mesh", "check", open});
  EXPECT_EQ(r.code, 2) << r.out;
  expectOneErrorLine(r);
  EXPECT_NE(r.err.find(open), std::string::npos) << r.err;

  const std::string flipped = writeTetra("tetra_flip", {good[0], good[1], good[2], {1, 3, 2}});
  r = voxcam({"mesh", "check", flipped});
  EXPECT_EQ(r.code, 2) << r.out;
  expectOneErrorLine(r);
  const std::string fixed = ::testing::TempDir() + "tetra_fixed_" + std::to_string(getpid()) + ".stl";
  r = voxcam({"mesh", "check", flipped, "--repair", "-o", fixed});
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  r = voxcam({"mesh", "check", fixed});
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  for (const auto& p : {ok, open, flipped, fixed}) std::remove(p.c_str());
}

TEST(Cli, MeshCheckRepairNeedsOutput) {
  const Result r = voxcam({"mesh", "check", "p.stl", "--repair"});
  EXPECT_EQ(r.code, 2);
  expectOneErrorLine(r);
}

// `voxcam run` on a tiny steep-and-shallow scene (issue 24): timing_s keeps its stages and breaks
// plan, load and measure into steps, none negative and summing to at most their stage; the
// contours' drops are part of the contours; --progress lines prints a line per step.
TEST(Cli, RunTimesEveryStep) {
  const std::string dir = ::testing::TempDir() + "voxcam_cli_steps_" + std::to_string(getpid());
  const std::string scene = dir + ".json";
  {
    std::ofstream f(scene);
    f << R"({"name": "steps", "part": {"generate": "pocket"}, "blank": "box:0,0,0,50,40,21",
             "tools": {"T1": {"type": "ball", "D": 6, "flute": 30, "stickout": 40}},
             "operations": [{"type": "finish", "tool": "T1", "stepover": 2,
                             "strategy": "steep_and_shallow"}],
             "machine": {"safe_z": 30}, "simulation": {"voxel": 1.0},
             "acceptance": {"max_gouge_mm": 5, "max_scallop_mm": 5, "max_residual_mm": 50,
                            "ignore_uncut": true}})";
  }
  const Result r = voxcam({"--progress", "lines", "run", scene, "--out", dir, "--no-render"});
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* line : {"plan part", "plan voxelize", "plan ray casts", "plan finish raster",
                           "plan contours", "plan linking", "plan post", "load mesh_check",
                           "load blank", "simulate cut", "measure samples"})
    EXPECT_NE(r.err.find(std::string("voxcam: ") + line), std::string::npos) << line << "\n"
                                                                             << r.err;
  const nlohmann::json t = nlohmann::json::parse(slurp(dir + "/metrics.json")).at("timing_s");
  for (const char* k : {"plan", "load", "simulate", "measure", "render"})
    ASSERT_TRUE(t.contains(k) && t[k].is_number()) << k;
  const auto sum = [&](const char* group, size_t count) {
    EXPECT_EQ(t.at(group).size(), count) << group << ": " << t.at(group).dump();
    double s = 0;
    for (const auto& [k, v] : t.at(group).items()) {
      EXPECT_GE(v.get<double>(), 0.0) << group << "." << k;
      if (k != "contours_mesh_drop") s += v.get<double>();
    }
    return s;
  };
  const double slack = 1e-6;
  EXPECT_LE(sum("plan_steps", 10), t["plan"].get<double>() + slack) << t.dump();
  EXPECT_LE(sum("load_steps", 5), t["load"].get<double>() + slack) << t.dump();
  EXPECT_LE(sum("measure_steps", 2), t["measure"].get<double>() + slack) << t.dump();
  const nlohmann::json& p = t["plan_steps"];
  EXPECT_GT(p["contours"].get<double>(), 0.0);  // the pocket's walls are steep
  EXPECT_LE(p["contours_mesh_drop"].get<double>(), p["contours"].get<double>());
  EXPECT_GT(p["part"].get<double>(), 0.0);
  EXPECT_GT(p["voxelize"].get<double>(), 0.0);
  std::remove(scene.c_str());
}

}  // namespace
