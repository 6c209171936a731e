// SPEC.json parsing (key-path errors), checks, verdict and the JUnit report.
#include "simulator/acceptance.h"

#include <gtest/gtest.h>

#include "core/errors.h"

namespace voxcam::simulator {
namespace {

TEST(Acceptance, ParsesSpecAndDefaults) {
  const AcceptanceSpec d = parseSpec(nlohmann::json::object(), "s.json");
  EXPECT_DOUBLE_EQ(d.maxGougeMm, 0.005);
  EXPECT_DOUBLE_EQ(d.maxScallopMm, 0.02);
  EXPECT_DOUBLE_EQ(d.maxResidualMm, 0.35);
  EXPECT_FALSE(d.ignoreUncut);
  const AcceptanceSpec s = parseSpec(
      nlohmann::json::parse(
          R"({"max_gouge_mm": 0.01, "max_scallop_mm": 0.03, "max_residual_mm": 0.5, "ignore_uncut": true})"),
      "s.json");
  EXPECT_DOUBLE_EQ(s.maxGougeMm, 0.01);
  EXPECT_DOUBLE_EQ(s.maxScallopMm, 0.03);
  EXPECT_DOUBLE_EQ(s.maxResidualMm, 0.5);
  EXPECT_TRUE(s.ignoreUncut);
}

void expectError(const std::string& text, const std::string& where, const std::string& what) {
  try {
    parseSpec(nlohmann::json::parse(text), "SPEC.json");
    FAIL() << "no error for " << text;
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), where) << text;
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    EXPECT_EQ(e.exitCode(), 2);
  }
}

TEST(Acceptance, BadSpecsNameTheKeyPath) {
  expectError(R"({"max_gouge": 0.01})", "SPEC.json: max_gouge", "unknown key 'max_gouge'");
  expectError(R"({"max_scallop_mm": "0.02"})", "SPEC.json: max_scallop_mm", "expected a number");
  expectError(R"({"max_residual_mm": -1})", "SPEC.json: max_residual_mm", ">= 0");
  expectError(R"({"ignore_uncut": 1})", "SPEC.json: ignore_uncut", "true or false");
  expectError(R"([1, 2])", "SPEC.json", "expected a JSON object");
  EXPECT_THROW(loadSpec("/nonexistent/spec.json"), InputError);
}

TEST(Acceptance, ChecksAndVerdict) {
  AcceptanceSpec s;
  CheckInputs in;
  in.gougeMax = 0.001;
  in.scallopMax = 0.015;
  in.residualMax = 0.3;
  in.residualMaxFinished = 0.015;
  auto c = runChecks(s, in);
  ASSERT_EQ(c.size(), 4u);
  EXPECT_EQ(c[0].name, "max_gouge");
  EXPECT_EQ(c[1].name, "max_scallop");
  EXPECT_EQ(c[2].name, "max_residual");
  EXPECT_EQ(c[3].name, "uncut");
  EXPECT_TRUE(verdict(c));
  in.gougeMax = 0.02;
  c = runChecks(s, in);
  EXPECT_FALSE(c[0].pass);
  EXPECT_FALSE(verdict(c));
  EXPECT_NE(c[0].message.find("0.02"), std::string::npos);
  // Uncut material fails unless ignored; ignoring it also takes it out of the residual check.
  in.gougeMax = 0;
  in.uncutArea = 2;
  in.uncutMax = 0.8;
  in.residualMax = 0.8;
  EXPECT_FALSE(verdict(runChecks(s, in)));
  s.ignoreUncut = true;
  c = runChecks(s, in);
  EXPECT_EQ(c.size(), 3u);
  EXPECT_TRUE(verdict(c));
  EXPECT_DOUBLE_EQ(c[2].value, 0.015);
  const nlohmann::json j = checksJson(c);
  ASSERT_EQ(j.size(), 3u);
  EXPECT_EQ(j[0]["name"], "max_gouge");
  EXPECT_TRUE(j[0].contains("limit") && j[0].contains("value") && j[0]["pass"].get<bool>());
}

TEST(Acceptance, JunitHasOneTestcasePerCheck) {
  AcceptanceSpec s;
  CheckInputs in;
  in.gougeMax = 0.5;
  const auto c = runChecks(s, in);
  const std::string x = junitXml(c, 1.5);
  EXPECT_EQ(x.rfind("<?xml", 0), 0u);
  size_t n = 0;
  for (size_t p = x.find("<testcase "); p != std::string::npos; p = x.find("<testcase ", p + 1))
    ++n;
  EXPECT_EQ(n, c.size());
  EXPECT_NE(x.find("tests=\"4\" failures=\"1\""), std::string::npos) << x;
  EXPECT_NE(x.find("<failure message=\"gouge depth 0.5 mm exceeds the limit 0.005 mm\""),
            std::string::npos)
      << x;
}

}  // namespace
}  // namespace voxcam::simulator
