#include "gcode/expression.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "core/errors.h"

using namespace voxcam;
using namespace voxcam::gcode;

namespace {

struct Params : ParameterSource {
  std::map<int, double> num;
  std::map<std::string, double> names;
  double numbered(int i, int) override { return num.count(i) ? num[i] : 0.0; }
  double named(std::string_view n, int) override {
    auto it = names.find(std::string(n));
    if (it == names.end()) throw InputError("undefined");
    return it->second;
  }
  bool exists(std::string_view n) override { return names.count(std::string(n)) > 0; }
};

double ev(const std::string& s) {
  Params p;
  p.num[1] = 3;
  p.num[2] = 4;
  p.names["_GLOBAL"] = 10;
  p.names["LOCAL"] = -2;
  return evaluateExpression(s, p);
}

}  // namespace

TEST(Expression, Precedence) {
  EXPECT_DOUBLE_EQ(ev("[1+2*3]"), 7);
  EXPECT_DOUBLE_EQ(ev("[[1+2]*3]"), 9);
  EXPECT_DOUBLE_EQ(ev("[2**3*2]"), 16);
  EXPECT_DOUBLE_EQ(ev("[2*2**3]"), 16);
  EXPECT_DOUBLE_EQ(ev("[10-4-3]"), 3);  // left to right
  EXPECT_DOUBLE_EQ(ev("[12/3/2]"), 2);
  EXPECT_DOUBLE_EQ(ev("[1+2 GT 2]"), 1);  // comparison binds looser than +
  EXPECT_DOUBLE_EQ(ev("[1 LT 2 AND 3 LT 2]"), 0);
  EXPECT_DOUBLE_EQ(ev("[1 OR 0 XOR 1]"), 0);
  EXPECT_DOUBLE_EQ(ev("[-2*-3]"), 6);
}

TEST(Expression, ModAndComparisons) {
  EXPECT_DOUBLE_EQ(ev("[7 MOD 3]"), 1);
  EXPECT_DOUBLE_EQ(ev("[-7 MOD 3]"), 2);  // LinuxCNC: result made non-negative
  EXPECT_DOUBLE_EQ(ev("[1 EQ 1.00001]"), 1);  // TOLERANCE_EQUAL 1e-4
  EXPECT_DOUBLE_EQ(ev("[1 NE 1.001]"), 1);
  EXPECT_DOUBLE_EQ(ev("[2 GE 2]"), 1);
  EXPECT_DOUBLE_EQ(ev("[2 LE 1]"), 0);
}

TEST(Expression, Functions) {
  EXPECT_NEAR(ev("[SIN[30]]"), 0.5, 1e-15);
  EXPECT_NEAR(ev("[COS[60]]"), 0.5, 1e-15);
  EXPECT_NEAR(ev("[TAN[45]]"), 1.0, 1e-15);
  EXPECT_NEAR(ev("[ASIN[1]]"), 90.0, 1e-12);
  EXPECT_NEAR(ev("[ACOS[0]]"), 90.0, 1e-12);
  EXPECT_NEAR(ev("[ATAN[1]/[-1]]"), 135.0, 1e-12);
  EXPECT_DOUBLE_EQ(ev("[SQRT[16]]"), 4);
  EXPECT_DOUBLE_EQ(ev("[ABS[-2.5]]"), 2.5);
  EXPECT_DOUBLE_EQ(ev("[FIX[-2.5]]"), -3);
  EXPECT_DOUBLE_EQ(ev("[FUP[2.1]]"), 3);
  EXPECT_DOUBLE_EQ(ev("[ROUND[2.5]]"), 3);
  EXPECT_DOUBLE_EQ(ev("[ROUND[-2.5]]"), -3);
  EXPECT_NEAR(ev("[LN[EXP[2]]]"), 2.0, 1e-15);
  EXPECT_DOUBLE_EQ(ev("[EXISTS[#<_global>]]"), 1);
  EXPECT_DOUBLE_EQ(ev("[EXISTS[#<nope>]]"), 0);
}

TEST(Expression, Parameters) {
  EXPECT_DOUBLE_EQ(ev("[#1*#2]"), 12);
  EXPECT_DOUBLE_EQ(ev("[#<_global>+#<local>]"), 8);
  EXPECT_DOUBLE_EQ(ev("#[1+1]"), 4);   // computed parameter number
  EXPECT_DOUBLE_EQ(ev("-#1"), -3);
}

TEST(Expression, Errors) {
  EXPECT_THROW(ev("[1/0]"), InputError);
  EXPECT_THROW(ev("[SQRT[-1]]"), InputError);
  EXPECT_THROW(ev("[ACOS[2]]"), InputError);
  EXPECT_THROW(ev("[LN[0]]"), InputError);
  EXPECT_THROW(ev("[#<undefined>]"), InputError);
  EXPECT_THROW(ev("[1 [2]]"), InputError);
  EXPECT_DOUBLE_EQ(ev("[1 2]"), 12);  // blanks are insignificant, as in LinuxCNC
}
