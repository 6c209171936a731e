#include "core/units.h"

#include <gtest/gtest.h>

#include <string>

#include "core/errors.h"

namespace voxcam {
namespace {

TEST(Units, InchToMm) {
  EXPECT_EQ(kMmPerInch, 25.4);
  EXPECT_EQ(toMm(2, true), 50.8);
  EXPECT_EQ(toMm(2, false), 2);
  EXPECT_EQ(toMm(-0.5, true), -12.7);
}

TEST(Units, ParseNumberAcceptsPlainDecimals) {
  EXPECT_EQ(parseNumber("6", "d"), 6);
  EXPECT_EQ(parseNumber("-1.5", "d"), -1.5);
  EXPECT_EQ(parseNumber("+4", "d"), 4);
  EXPECT_EQ(parseNumber("2e-3", "d"), 0.002);
  EXPECT_EQ(parseNumber("3.175", "d"), 3.175);
  EXPECT_EQ(parseNumber(".5", "d"), 0.5);
  EXPECT_EQ(parseNumber("1E2", "d"), 100);
}

TEST(Units, ParseNumberRefusesAnythingElse) {
  for (const char* s : {"", "abc", "6mm", " 6", "6 ", "nan", "inf", "-inf", "1e400", "+-3", "++3",
                        "+", "-", "0x10", "--1", "1,5", "1.2.3", "e5"}) {
    try {
      parseNumber(s, "diameter");
      ADD_FAILURE() << "accepted '" << s << "'";
    } catch (const InputError& e) {
      EXPECT_TRUE(std::string(e.what()).starts_with("diameter ")) << e.what();
    }
  }
  try {
    parseNumber("abc", "diameter");
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "diameter 'abc' is not a number");
  }
}

TEST(Units, FormatNumber) {
  EXPECT_EQ(formatNumber(3), "3");
  EXPECT_EQ(formatNumber(0.1), "0.1");
  EXPECT_EQ(formatNumber(-0.0), "0");
  EXPECT_EQ(formatNumber(28.636253), "28.6363");
}

}  // namespace
}  // namespace voxcam
