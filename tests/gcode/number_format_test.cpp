// The G-code number formatter's integer fast path gives std::to_chars' text for every input:
// random coordinates at every decimal count, exact and near ties (where the fast path must hand
// over), negative zeros, huge and non-finite values.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "gcode/number_format.h"

using voxcam::gcode::formatNumber;
using voxcam::gcode::formatNumberReference;

namespace {

void expectSame(double v, int dec, bool keep) {
  ASSERT_EQ(formatNumber(v, dec, keep), formatNumberReference(v, dec, keep))
      << "v=" << v << " dec=" << dec << " keepPoint=" << keep;
}

TEST(NumberFormat, FastPathEqualsToCharsOnRandomCoordinates) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> mm(-2000, 2000), small(-1, 1), unit(0, 1);
  for (int n = 0; n < 300000; ++n) {
    const int dec = int(rng() % 10);
    const double v = n % 3 == 0 ? mm(rng) : n % 3 == 1 ? small(rng) * 1e-3 : small(rng);
    expectSame(v, dec, n % 2 == 0);
  }
}

TEST(NumberFormat, TiesAndNearTiesEqualToChars) {
  for (int dec = 0; dec <= 9; ++dec) {
    const double q = std::pow(10.0, dec);
    for (long long k = -2000; k <= 2000; ++k) {
      const double tie = (double(k) + 0.5) / q;  // the nearest double to a half
      for (double v : {tie, std::nextafter(tie, 1e300), std::nextafter(tie, -1e300),
                       double(k) / q, (double(k) + 0.4999999) / q, (double(k) + 0.5000001) / q}) {
        expectSame(v, dec, false);
        expectSame(v, dec, true);
      }
    }
  }
}

TEST(NumberFormat, SpecialValues) {
  const double inf = std::numeric_limits<double>::infinity();
  for (double v : {0.0, -0.0, -1e-12, 1e-12, -0.00004, 0.00005, -0.00005, 1e14, -1e14, 1e15,
                   3e20, -7.5e300, 123456789.123456789, inf, -inf})
    for (int dec = 0; dec <= 9; ++dec) {
      expectSame(v, dec, false);
      expectSame(v, dec, true);
    }
  EXPECT_EQ(formatNumber(-0.0, 4, false), "0");
  EXPECT_EQ(formatNumber(-0.00001, 4, true), "0.");
  EXPECT_EQ(formatNumber(10, 3, true), "10.");
  EXPECT_EQ(formatNumber(2.50004, 4, false), "2.5");
  EXPECT_EQ(formatNumber(-0.12345, 3, false), "-0.123");
  EXPECT_EQ(formatNumber(0.5, 0, false), "0");   // to_chars rounds the exact tie to even
  EXPECT_EQ(formatNumber(1.5, 0, false), "2");
}

}  // namespace

// sameNumberText (the post's "did this word change" test) agrees with comparing the texts, on
// neighbouring values that round together or apart, zeros of both signs, ties and huge values.
TEST(NumberFormat, SameTextEqualsComparingTexts) {
  using voxcam::gcode::numberKey;
  using voxcam::gcode::sameNumberText;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> mm(-500, 500), jitter(-2e-4, 2e-4);
  size_t same = 0, differ = 0;
  const auto check = [&](double a, double b, int dec, bool keep) {
    const bool texts = formatNumber(a, dec, keep) == formatNumber(b, dec, keep);
    ASSERT_EQ(sameNumberText(a, b, dec, keep), texts)
        << "a=" << a << " b=" << b << " dec=" << dec << " keepPoint=" << keep;
    (texts ? same : differ)++;
  };
  for (int n = 0; n < 200000; ++n) {
    const int dec = int(rng() % 10);
    const double a = mm(rng), b = a + jitter(rng) * std::pow(10.0, 4 - dec);
    check(a, b, dec, n % 2 == 0);
  }
  // Both outcomes occur often: the random pairs do test something.
  EXPECT_GT(same, 20000u);
  EXPECT_GT(differ, 20000u);
  for (int dec = 0; dec <= 9; ++dec) {
    const double q = std::pow(10.0, dec);
    for (double a : {0.0, -0.0, -0.4 / q, 0.4 / q, 0.5 / q, -0.5 / q, 2.5 / q, 1e15, -3e20})
      for (double b : {0.0, -0.0, -0.4 / q, 0.4 / q, 0.5 / q, 0.6 / q, 3.0 / q, 1e15})
        for (bool keep : {false, true}) check(a, b, dec, keep);
  }
  int64_t k = 7;
  EXPECT_TRUE(numberKey(-0.00004, 4, k));
  EXPECT_EQ(k, 0);  // "-0" is "0"
  EXPECT_FALSE(numberKey(0.00005, 4, k));  // a near tie: to_chars decides
  EXPECT_FALSE(numberKey(std::numeric_limits<double>::quiet_NaN(), 4, k));
}
