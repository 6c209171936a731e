// SWEEP.json: the grid in the order written, explicit lists, program lists, fixed overrides and
// the objective; every bad key or value refused with its variant and path before anything runs.
#include "tools/sweep/sweep_spec.h"

#include <gtest/gtest.h>

#include "core/errors.h"
#include "sweep/sweep_test_util.h"

using namespace voxcam::sweep;
using nlohmann::json;
using sweep_test::inputErrorOf;
namespace fs = std::filesystem;

namespace {

struct Files {
  fs::path dir;
  explicit Files(const std::string& name) : dir(sweep_test::scratch(name)) {
    sweep_test::write(dir / "base.json", sweep_test::kBaseScene);
  }
  std::string sweep(const std::string& text) {
    sweep_test::write(dir / "sweep.json", text);
    return (dir / "sweep.json").string();
  }
};

}  // namespace

TEST(SweepSpec, GridFirstKeySlowestInFileOrder) {
  Files f("grid");
  const Sweep s = loadSweep(f.sweep(R"({"scene": "base.json", "vary": {
      "operations[1].stepover": [1, 2, 3], "tools.T2": ["flat:6", "flat:4"]}})"));
  ASSERT_EQ(s.variants.size(), 6u);
  ASSERT_EQ(s.keys, (std::vector<std::string>{"operations[1].stepover", "tools.T2"}));
  EXPECT_EQ(s.variants[0].params[0].second, 1);
  EXPECT_EQ(s.variants[0].params[1].second, "flat:6");
  EXPECT_EQ(s.variants[1].params[1].second, "flat:4");
  EXPECT_EQ(s.variants[5].params[0].second, 3);
  EXPECT_EQ(s.variants[5].params[1].second, "flat:4");
  EXPECT_EQ(s.objective.metric, "cycle_time_s");
  EXPECT_TRUE(s.objective.minimize);
  const voxcam::scene::Scene sc = buildVariant(s, 3);  // stepover 2, flat:4
  EXPECT_DOUBLE_EQ(sc.operations[1].stepover, 2);
  EXPECT_EQ(sc.tools.at("T2"), "flat:4");
  EXPECT_EQ(sc.tools.at("T1"), "flat:10:@30");
}

TEST(SweepSpec, ExplicitListSetAndObjective) {
  Files f("list");
  const Sweep s = loadSweep(f.sweep(R"({"scene": "base.json",
      "variants": [{"operations[1].angle": 90}, {"operations[1].stepover": 1.5, "machine.feed": 900}],
      "set": {"simulation.voxel": 0.8},
      "objective": {"metric": "scallop.max_mm", "goal": "max"},
      "slurm": {"partition": "cpu", "max_parallel": 2, "cpus_per_task": 4}})"));
  ASSERT_EQ(s.variants.size(), 2u);
  EXPECT_EQ(s.keys, (std::vector<std::string>{"operations[1].angle", "operations[1].stepover",
                                              "machine.feed"}));
  const auto a = buildVariant(s, 0), b = buildVariant(s, 1);
  EXPECT_DOUBLE_EQ(a.voxel, 0.8);
  EXPECT_DOUBLE_EQ(a.operations[1].angleDeg, 90);
  EXPECT_DOUBLE_EQ(b.operations[1].stepover, 1.5);
  EXPECT_DOUBLE_EQ(b.machine.feed, 900);
  EXPECT_EQ(s.objective.metric, "scallop.max_mm");
  EXPECT_FALSE(s.objective.minimize);
  EXPECT_EQ(s.slurm.partition, "cpu");
  EXPECT_EQ(s.slurm.maxParallel, 2);
  EXPECT_EQ(s.slurm.cpusPerTask, 4);
  // Stored in DIR/sweep.json and read back unchanged.
  const Sweep back = sweepFromJson(sweepToJson(s), "x");
  EXPECT_EQ(sweepToJson(back), sweepToJson(s));
}

TEST(SweepSpec, ProgramsAgainstOnePart) {
  Files f("programs");
  sweep_test::write(f.dir / "a.ngc", "G0 Z30\nM2\n");
  sweep_test::write(f.dir / "b.ngc", "G0 Z25\nM2\n");
  const Sweep s = loadSweep(f.sweep(R"({"programs": ["a.ngc", "b.ngc"],
      "part": {"generate": "plate"}, "blank": "box:0,0,0,40,30,12",
      "tools": {"T1": "flat:6"}, "simulation": {"voxel": 0.5}})"));
  ASSERT_EQ(s.variants.size(), 2u);
  EXPECT_TRUE(s.programs);
  const auto sc = buildVariant(s, 1);
  EXPECT_EQ(fs::path(sc.gcode).filename(), "b.ngc");
  EXPECT_TRUE(sc.operations.empty());
  // With a base scene instead: its operations give way to the programs.
  const Sweep t = loadSweep(f.sweep(R"({"scene": "base.json", "programs": ["a.ngc"]})"));
  EXPECT_TRUE(buildVariant(t, 0).operations.empty());
  EXPECT_NE(inputErrorOf([&] {
              (void)loadSweep(f.sweep(R"({"scene": "base.json",
      "programs": ["a.ngc", "nope.ngc"]})"));
            }).find("programs[1]: file not found"),
            std::string::npos);
}

TEST(SweepSpec, BadValueNamesItsVariantAndPath) {
  Files f("badvalue");
  const std::string e = inputErrorOf([&] {
    (void)loadSweep(f.sweep(R"({"scene": "base.json", "vary": {
        "operations[1].stepover": [1, 2], "tools.T2": ["flat:6", "flat:-4"]}})"));
  });
  EXPECT_NE(e.find("variant 1 (operations[1].stepover=1, tools.T2=\"flat:-4\"): tools.T2:"),
            std::string::npos)
      << e;
  const std::string n = inputErrorOf([&] {
    (void)loadSweep(f.sweep(R"({"scene": "base.json", "variants": [
        {"operations[1].stepover": 1}, {"operations[1].stepover": -0.5}]})"));
  });
  EXPECT_NE(n.find("variant 1 (operations[1].stepover=-0.5): operations[1].stepover: expected a "
                   "number > 0, got -0.5"),
            std::string::npos)
      << n;
}

TEST(SweepSpec, BadKeyNamesItsVariantAndPath) {
  Files f("badkey");
  std::string e = inputErrorOf([&] {
    (void)loadSweep(f.sweep(R"({"scene": "base.json", "vary": {"operations[1].stepovr": [1]}})"));
  });
  EXPECT_NE(e.find("variant 0 (operations[1].stepovr=1): operations[1].stepovr: unknown key"),
            std::string::npos)
      << e;
  e = inputErrorOf([&] {
    (void)loadSweep(f.sweep(R"({"scene": "base.json", "vary": {"operations[4].angle": [0]}})"));
  });
  EXPECT_NE(e.find("variant 0 (operations[4].angle=0): operations[4].angle: operations has 2 "
                   "entries, no [4]"),
            std::string::npos)
      << e;
  e = inputErrorOf([&] {
    (void)loadSweep(f.sweep(R"({"scene": "base.json", "vary": {"operations[1]..angle": [0]}})"));
  });
  EXPECT_NE(e.find("vary.\"operations[1]..angle\": not a scene key path"), std::string::npos) << e;
}

TEST(SweepSpec, RefusesMalformedSweeps) {
  Files f("malformed");
  const auto err = [&](const std::string& text) {
    return inputErrorOf([&] { (void)loadSweep(f.sweep(text)); });
  };
  EXPECT_NE(err(R"({"scene": "base.json"})").find("exactly one of"), std::string::npos);
  EXPECT_NE(err(R"({"scene": "base.json", "vary": {"tools.T2": []}})")
                .find("vary.tools.T2: expected a non-empty array"),
            std::string::npos);
  EXPECT_NE(err(R"({"scene": "base.json", "vary": {"tools.T2": ["flat:6"]}, "objectiv": "x"})")
                .find("objectiv: unknown key"),
            std::string::npos);
  EXPECT_NE(err(R"({"scene": "base.json", "vary": {"tools.T2": ["flat:6"]}, "objective": "a..b"})")
                .find("objective: expected a metrics.json path"),
            std::string::npos);
  EXPECT_NE(
      err(R"({"scene": "nope.json", "vary": {"tools.T2": ["flat:6"]}})").find("cannot read file"),
      std::string::npos);
  EXPECT_NE(
      err(R"({"scene": "base.json", "vary": {"tools.T2": ["flat:6"]}, "slurm": {"max_parallel": -1}})")
          .find("slurm.max_parallel"),
      std::string::npos);
  EXPECT_NE(err("{\"scene\": \n\"base.json\",").find("invalid JSON"), std::string::npos);
}

TEST(SweepSpec, BundledSweepsLoad) {
  const fs::path dir = fs::path(VOXCAM_TEST_DATA).parent_path().parent_path() / "scenes/sweeps";
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() != ".json") continue;
    EXPECT_NO_THROW({
      const Sweep s = loadSweep(e.path().string());
      EXPECT_GE(s.variants.size(), 2u);
    }) << e.path();
    ++n;
  }
  EXPECT_GE(n, 1);
}
