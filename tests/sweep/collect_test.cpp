// A sweep folder filled by tasks with a fake runner (no planning): the temporary-then-rename
// result folders, collect's table, the best = the fastest variant that passes, missing and
// failed variants listed, and the resume list.
#include "tools/sweep/collect.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <sstream>

#include "core/errors.h"
#include "sweep/sweep_test_util.h"
#include "tools/sweep/sweep_status.h"
#include "tools/sweep/task.h"

using namespace voxcam::sweep;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

// cycle time 100 / stepover, scallop 0.01 · stepover, passes up to stepover 3; stepover 5
// throws unless allowed.
bool gAllowFive = false;
TaskOutput fakeRun(const voxcam::scene::Scene& sc, const std::string& out, bool) {
  const double so = sc.operations[1].stepover;
  if (so == 5 && !gAllowFive) throw voxcam::InputError("the planner refused", "fake");
  fs::create_directories(out);
  const std::string prog = (fs::path(out) / "pocket.ngc").string();
  sweep_test::write(prog, "(stepover " + json(so).dump() + ")\nM2\n");
  json m = {{"cycle_time_s", 100 / so},
            {"scallop", {{"max_mm", 0.01 * so}}},
            {"gouge", {{"max_depth_mm", 0.0}, {"worst", json::array()}}},
            {"verdict", so <= 3 ? "pass" : "fail"},
            {"gcode", prog},
            {"timing_s", {{"plan", 0.5}, {"simulate", 0.25}}}};
  sweep_test::write(fs::path(out) / "metrics.json", m.dump());
  return {m, prog, ""};
}

std::vector<std::vector<std::string>> csvRows(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::string cell;
    std::istringstream ls(line);
    while (std::getline(ls, cell, ',')) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.push_back("");
    rows.push_back(cells);
  }
  return rows;
}

size_t column(const std::vector<std::string>& header, const std::string& name) {
  return size_t(std::find(header.begin(), header.end(), name) - header.begin());
}

}  // namespace

TEST(SweepCollect, BestIsTheFastestThatPassesAndNothingIsLost) {
  const fs::path dir = sweep_test::scratch("collect");
  sweep_test::write(dir / "base.json", sweep_test::kBaseScene);
  sweep_test::write(dir / "s.json", R"({"scene": "base.json",
      "vary": {"operations[1].stepover": [1, 2, 3, 4, 5]}})");
  const Sweep s = loadSweep((dir / "s.json").string());
  const SweepDir d = createSweepDir(s, (dir / "out").string());
  EXPECT_THROW(createSweepDir(s, (dir / "out").string()), voxcam::UsageError);

  gAllowFive = false;
  for (long long k : {0, 1, 3}) runTask(d.root, k, fakeRun);
  EXPECT_THROW(runTask(d.root, 4, fakeRun), voxcam::InputError);
  EXPECT_THROW(runTask(d.root, 5, fakeRun), voxcam::UsageError);
  sweep_test::write(d.exitFile(4), "2\n");
  sweep_test::write(d.errLog(4), "voxcam: error: the planner refused (fake)\n");
  // Only complete folders under final names; no temporary left by the failed task.
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(fs::path(d.root) / "variants"))
    names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"0", "1", "3"}));
  const json task = json::parse(sweep_test::readFile(fs::path(d.variant(1)) / "task.json"));
  EXPECT_EQ(task["variant"], 1);
  EXPECT_EQ(task["engine"], "local");
  EXPECT_EQ(task["program"], "pocket.ngc");
  EXPECT_GE(task["work_s"].get<double>(), 0);
  // Paths the runner wrote under the temporary name point into the final folder.
  const json m1 = json::parse(sweep_test::readFile(fs::path(d.variant(1)) / "metrics.json"));
  EXPECT_EQ(m1["gcode"], d.variant(1) + "/pocket.ngc");

  Results r = collectSweep(d.root);
  ASSERT_TRUE(r.best.has_value());
  EXPECT_EQ(r.rows[*r.best].variant, 1u);  // 50 s; variant 3 is faster (25 s) but fails
  EXPECT_EQ(r.pass, 2u);
  EXPECT_EQ(r.fail, 1u);
  EXPECT_EQ(r.missing, (std::vector<size_t>{2}));
  EXPECT_EQ(r.failed, (std::vector<size_t>{4}));
  EXPECT_NE(r.why.find("variant 1 (operations[1].stepover=2): lowest cycle_time_s 50"),
            std::string::npos)
      << r.why;
  EXPECT_EQ(sweep_test::readFile(fs::path(d.root) / "best.ngc"), "(stepover 2.0)\nM2\n");
  const json best = json::parse(sweep_test::readFile(fs::path(d.root) / "best.json"));
  EXPECT_EQ(best["variant"], 1);
  EXPECT_DOUBLE_EQ(best["objective"]["value"].get<double>(), 50);
  EXPECT_EQ(best["program"], "variants/1/pocket.ngc");

  const auto rows = csvRows(sweep_test::readFile(fs::path(d.root) / "results.csv"));
  ASSERT_EQ(rows.size(), 6u);
  const auto& h = rows[0];
  const size_t cStatus = column(h, "status"), cCycle = column(h, "cycle_time_s"),
               cKey = column(h, "operations[1].stepover"), cPlan = column(h, "plan_s"),
               cReason = column(h, "reason");
  ASSERT_LT(cCycle, h.size());
  ASSERT_LT(cKey, h.size());
  ASSERT_LT(cPlan, h.size());
  EXPECT_EQ(column(h, "gouge.worst"), h.size());  // arrays are not columns
  EXPECT_EQ(rows[2][cStatus], "pass");
  EXPECT_DOUBLE_EQ(std::stod(rows[2][cCycle]), 50);
  EXPECT_EQ(rows[2][cKey], "2");
  EXPECT_DOUBLE_EQ(std::stod(rows[2][cPlan]), 0.5);
  EXPECT_EQ(rows[3][cStatus], "missing");
  EXPECT_EQ(rows[4][cStatus], "fail");
  EXPECT_EQ(rows[5][cStatus], "failed");
  EXPECT_NE(rows[5][cReason].find("the planner refused"), std::string::npos);
  const json rj = json::parse(sweep_test::readFile(fs::path(d.root) / "results.json"));
  EXPECT_EQ(rj["rows"].size(), 5u);
  EXPECT_EQ(rj["best"], 1);
  EXPECT_DOUBLE_EQ(rj["rows"][1]["metrics"]["scallop.max_mm"].get<double>(), 0.02);
  const std::string html = sweep_test::readFile(fs::path(d.root) / "report.html");
  EXPECT_NE(html.find("best (1)"), std::string::npos);
  EXPECT_NE(html.find("<circle"), std::string::npos);
  EXPECT_NE(html.find("href='variants/1/metrics.json'"), std::string::npos);
  EXPECT_NE(html.find("href='logs/4.err'"), std::string::npos);

  // resume: only the missing and the failed variant run again, and the table completes.
  const SweepStatus st = sweepStatus(d, s);
  EXPECT_EQ(variantsToResume(st), (std::vector<size_t>{2, 4}));
  EXPECT_EQ(st.counts.at("missing"), 1u);
  EXPECT_EQ(st.counts.at("failed"), 1u);
  gAllowFive = true;
  for (size_t k : variantsToResume(st)) {
    clearVariantAttempt(d, k);
    runTask(d.root, (long long)k, fakeRun);
  }
  r = collectSweep(d.root);
  EXPECT_TRUE(r.missing.empty());
  EXPECT_TRUE(r.failed.empty());
  ASSERT_TRUE(r.best.has_value());
  EXPECT_EQ(r.rows[*r.best].variant, 2u);  // 33.3 s, passes
  EXPECT_EQ(sweep_test::readFile(fs::path(d.root) / "best.ngc"), "(stepover 3.0)\nM2\n");
}

TEST(SweepCollect, NoBestWhenNothingPasses) {
  const fs::path dir = sweep_test::scratch("nobest");
  sweep_test::write(dir / "base.json", sweep_test::kBaseScene);
  sweep_test::write(dir / "s.json", R"({"scene": "base.json",
      "vary": {"operations[1].stepover": [4]}})");
  const Sweep s = loadSweep((dir / "s.json").string());
  const SweepDir d = createSweepDir(s, (dir / "out").string());
  sweep_test::write(d.file("best.ngc"), "stale");
  runTask(d.root, 0, fakeRun);
  const Results r = collectSweep(d.root);
  EXPECT_FALSE(r.best.has_value());
  EXPECT_NE(r.why.find("no variant passed"), std::string::npos);
  EXPECT_FALSE(fs::exists(d.file("best.ngc")));
  EXPECT_TRUE(json::parse(sweep_test::readFile(d.file("best.json")))["variant"].is_null());
}

TEST(SweepCollect, MaximiseAnotherMetric) {
  Results r;
  Sweep s;
  s.objective = {"scallop.max_mm", false};
  for (double so : {1.0, 3.0, 2.0}) {
    ResultRow row;
    row.variant = r.rows.size();
    row.status = "pass";
    row.metrics = {{"scallop", {{"max_mm", so}}}};
    r.rows.push_back(row);
    s.variants.push_back({});
  }
  r.pass = 3;
  chooseBest(r, s);
  ASSERT_TRUE(r.best.has_value());
  EXPECT_EQ(*r.best, 1u);
  EXPECT_NE(r.why.find("highest scallop.max_mm 3"), std::string::npos) << r.why;
}
