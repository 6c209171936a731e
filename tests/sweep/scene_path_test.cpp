// Scene key paths: parsing, setting (objects created on the way, array elements required) and
// the error that names the path.
#include "tools/sweep/scene_path.h"

#include <gtest/gtest.h>

#include "core/errors.h"
#include "sweep/sweep_test_util.h"

using namespace voxcam::sweep;
using nlohmann::json;

TEST(ScenePath, ParsesKeysAndIndices) {
  const auto s = parseKeyPath("operations[1].stepover");
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(std::get<std::string>(s[0]), "operations");
  EXPECT_EQ(std::get<size_t>(s[1]), 1u);
  EXPECT_EQ(std::get<std::string>(s[2]), "stepover");
  EXPECT_EQ(parseKeyPath("tools.T2").size(), 2u);
  EXPECT_EQ(parseKeyPath("a[0][2]").size(), 3u);
}

TEST(ScenePath, RefusesMalformedPaths) {
  for (const char* bad : {"", ".a", "a.", "a..b", "a[", "a[x]", "[0]", "a]", "a[0]b", "a[-1]"}) {
    const std::string e = sweep_test::inputErrorOf([&] { (void)parseKeyPath(bad); });
    EXPECT_NE(e.find("not a scene key path"), std::string::npos) << bad << ": " << e;
  }
}

TEST(ScenePath, SetsValuesAndCreatesObjects) {
  json doc = json::parse(R"({"operations": [{"type": "rough"}, {"stepover": 1}], "tools": {}})");
  setAtPath(doc, "operations[1].stepover", 0.3);
  setAtPath(doc, "tools.T2", "ball:3");
  setAtPath(doc, "machine.feed", 1200);
  EXPECT_DOUBLE_EQ(doc["operations"][1]["stepover"].get<double>(), 0.3);
  EXPECT_EQ(doc["tools"]["T2"], "ball:3");
  EXPECT_EQ(doc["machine"]["feed"], 1200);
  EXPECT_EQ(doc["operations"][0]["type"], "rough");
}

TEST(ScenePath, NamesThePathWhenTheSceneHasNoSuchElement) {
  json doc = json::parse(R"({"operations": [{"type": "rough"}], "blank": "box:0,0,0,1,1,1"})");
  std::string e = sweep_test::inputErrorOf([&] { setAtPath(doc, "operations[3].stepover", 1); });
  EXPECT_NE(e.find("operations[3].stepover: operations has 1 entries, no [3]"), std::string::npos)
      << e;
  e = sweep_test::inputErrorOf([&] { setAtPath(doc, "blank.x", 1); });
  EXPECT_NE(e.find("blank.x: blank is not an object"), std::string::npos) << e;
  e = sweep_test::inputErrorOf([&] { setAtPath(doc, "blank[0]", 1); });
  EXPECT_NE(e.find("blank is not an array"), std::string::npos) << e;
}

TEST(ScenePath, FindsMetrics) {
  const json m = json::parse(R"({"cycle_time_s": 12.5, "scallop": {"max_mm": 0.02}})");
  ASSERT_NE(findAtPath(m, "scallop.max_mm"), nullptr);
  EXPECT_DOUBLE_EQ(findAtPath(m, "scallop.max_mm")->get<double>(), 0.02);
  EXPECT_DOUBLE_EQ(findAtPath(m, "cycle_time_s")->get<double>(), 12.5);
  EXPECT_EQ(findAtPath(m, "scallop.mean_mm"), nullptr);
  EXPECT_EQ(findAtPath(m, "cycle_time_s.x"), nullptr);
}
