#include "gcode/lexer.h"

#include <gtest/gtest.h>

#include "core/errors.h"

using namespace voxcam;
using namespace voxcam::gcode;

namespace {

// Keeps the source text alive: comment views point into it.
LexedLine lexLine(const std::string& text) {
  static Lexer lexer;
  static std::string keep;
  keep = text;
  LexedLine out;
  lexer.lex(keep, "t.ngc", 7, out);
  return out;
}

// Words as "G1 …" with exact values.
std::string words(const LexedLine& l) {
  std::string s;
  for (const Token& t : l.tokens) {
    if (!s.empty()) s += ' ';
    switch (t.kind) {
      case TokenKind::Word: s += char(t.code); break;
      case TokenKind::Number: {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%.10g", t.value);
        s += buf;
        break;
      }
      case TokenKind::Operator: s += "op" + std::to_string(t.code); break;
      case TokenKind::Hash: s += '#'; break;
      case TokenKind::Name:  // piecewise: GCC 12 misfires -Wrestrict on "<" + string (PR 105329)
        s += '<';
        s += t.text;
        s += '>';
        break;
      case TokenKind::LBracket: s += '['; break;
      case TokenKind::RBracket: s += ']'; break;
      case TokenKind::Equals: s += '='; break;
      case TokenKind::Function: s += "fn" + std::to_string(t.code); break;
      case TokenKind::Keyword: s += "kw" + std::to_string(t.code); break;
    }
  }
  return s;
}

}  // namespace

TEST(Lexer, WordsWithAndWithoutSpaces) {
  EXPECT_EQ(words(lexLine("G1X40.000A2.144Z20.048F3000.0")),
            "G 1 X 40 A 2.144 Z 20.048 F 3000");
  EXPECT_EQ(words(lexLine("G1 X 10 Y - 2")), "G 1 X 10 Y op1 2");
  EXPECT_EQ(words(lexLine("  g01   x1.5  ")), "G 1 X 1.5");
}

TEST(Lexer, NumbersParseExactly) {
  // The fast path must give the correctly rounded double, as strtod does.
  for (const char* n : {"0.1", "123.456", ".53", "5.", "0.0000001", "99999.9999", "1234567890.12345",
                        "0.12345678901234567890"}) {
    LexedLine l = lexLine(std::string("X") + n);
    ASSERT_EQ(l.tokens.size(), 2u) << n;
    EXPECT_EQ(l.tokens[1].value, std::strtod(n, nullptr)) << n;
  }
}

TEST(Lexer, LeadingDotsAndSigns) {
  EXPECT_EQ(words(lexLine("G03 X-14.566 Z.189 I-.53 J-.53")),
            "G 3 X op1 14.566 Z 0.189 I op1 0.53 J op1 0.53");
}

TEST(Lexer, CommentsKeptAndRemoved) {
  LexedLine l = lexLine("G0 X1 (T1 D=6 CR=3 - FLAT END MILL) Y2 ; tail note");
  EXPECT_EQ(words(l), "G 0 X 1 Y 2");
  ASSERT_EQ(l.comments.size(), 2u);
  EXPECT_EQ(l.comments[0], "T1 D=6 CR=3 - FLAT END MILL");
  EXPECT_EQ(l.comments[1], " tail note");
  // Column of Y is its column in the source line.
  EXPECT_EQ(l.tokens[4].col, 37);
}

TEST(Lexer, CrLfPercentAndBlockDelete) {
  LexedLine crlf = lexLine("G1 X1\r");
  EXPECT_EQ(words(crlf), "G 1 X 1");
  EXPECT_TRUE(lexLine("%").percent);
  LexedLine del = lexLine("/G0 X5");
  EXPECT_TRUE(del.blockDelete);
  EXPECT_EQ(words(del), "G 0 X 5");
  EXPECT_EQ(words(lexLine("N0100 G00")), "N 100 G 0");
}

TEST(Lexer, ParametersExpressionsAndOWords) {
  EXPECT_EQ(words(lexLine("#<_Foo Bar>=[1+#2*SIN[30]]")),
            "# <_FOOBAR> = [ 1 op0 # 2 op2 fn10 [ 30 ] ]");
  EXPECT_EQ(words(lexLine("o100 while [#1 LT 10]")), "O 100 kw8 [ # 1 op13 10 ]");
  EXPECT_EQ(words(lexLine("o<sub> call [1] [2]")), "O <SUB> kw2 [ 1 ] [ 2 ]");
  EXPECT_EQ(words(lexLine("X[2**3 MOD 5]")), "X [ 2 op5 3 op4 5 ]");
}

TEST(Lexer, ErrorsNameLineAndColumn) {
  try {
    lexLine("G1 X1 $");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.location().line, 7);
    EXPECT_EQ(e.location().col, 7);
  }
  EXPECT_THROW(lexLine("G1 (open comment"), InputError);
  EXPECT_THROW(lexLine("X[1+2"), InputError);
}
