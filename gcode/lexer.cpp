#include "gcode/lexer.h"

#include <cctype>
#include <charconv>
#include <cstring>

#include "core/errors.h"

namespace voxcam::gcode {
namespace {

struct NameCode {
  const char* name;
  uint8_t code;
};

constexpr NameCode kOps[] = {
    {"MOD", uint8_t(Op::Mod)}, {"AND", uint8_t(Op::And)}, {"OR", uint8_t(Op::Or)},
    {"XOR", uint8_t(Op::Xor)}, {"EQ", uint8_t(Op::Eq)},   {"NE", uint8_t(Op::Ne)},
    {"GT", uint8_t(Op::Gt)},   {"GE", uint8_t(Op::Ge)},   {"LT", uint8_t(Op::Lt)},
    {"LE", uint8_t(Op::Le)}};
constexpr NameCode kFuncs[] = {
    {"ABS", uint8_t(Func::Abs)},   {"ACOS", uint8_t(Func::Acos)}, {"ASIN", uint8_t(Func::Asin)},
    {"ATAN", uint8_t(Func::Atan)}, {"COS", uint8_t(Func::Cos)},   {"EXP", uint8_t(Func::Exp)},
    {"FIX", uint8_t(Func::Fix)},   {"FUP", uint8_t(Func::Fup)},   {"LN", uint8_t(Func::Ln)},
    {"ROUND", uint8_t(Func::Round)}, {"SIN", uint8_t(Func::Sin)}, {"SQRT", uint8_t(Func::Sqrt)},
    {"TAN", uint8_t(Func::Tan)},   {"EXISTS", uint8_t(Func::Exists)}};
constexpr NameCode kKeywords[] = {
    {"SUB", uint8_t(OKeyword::Sub)},         {"ENDSUB", uint8_t(OKeyword::EndSub)},
    {"CALL", uint8_t(OKeyword::Call)},       {"RETURN", uint8_t(OKeyword::Return)},
    {"IF", uint8_t(OKeyword::If)},           {"ELSEIF", uint8_t(OKeyword::ElseIf)},
    {"ELSE", uint8_t(OKeyword::Else)},       {"ENDIF", uint8_t(OKeyword::EndIf)},
    {"WHILE", uint8_t(OKeyword::While)},     {"ENDWHILE", uint8_t(OKeyword::EndWhile)},
    {"DO", uint8_t(OKeyword::Do)},           {"REPEAT", uint8_t(OKeyword::Repeat)},
    {"ENDREPEAT", uint8_t(OKeyword::EndRepeat)}, {"BREAK", uint8_t(OKeyword::Break)},
    {"CONTINUE", uint8_t(OKeyword::Continue)}};

template <size_t N>
int lookup(const NameCode (&table)[N], std::string_view s) {
  for (const auto& e : table)
    if (s == e.name) return e.code;
  return -1;
}

inline bool isUpper(char c) { return c >= 'A' && c <= 'Z'; }
inline bool isDigit(char c) { return c >= '0' && c <= '9'; }

}  // namespace

void Lexer::lex(std::string_view line, const std::string& file, int lineNo, LexedLine& out) {
  out.tokens.clear();
  out.comments.clear();
  out.blockDelete = false;
  out.percent = false;
  auto fail = [&](const std::string& msg, int col) -> void {
    throw InputError(msg, SourceLocation{file, lineNo, col});
  };

  // Pass 1: strip blanks and comments, upper-case (buffers sized once, written by index).
  const size_t n = line.size();
  if (compact_.size() < n) {
    compact_.resize(n);
    cols_.resize(n);
  }
  size_t m = 0;
  for (size_t i = 0; i < n; ++i) {
    char c = line[i];
    if (c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v') continue;
    if (c == '(') {
      size_t j = i + 1;
      while (j < n && line[j] != ')') {
        if (line[j] == '(') fail("nested comment found", int(j + 1));
        ++j;
      }
      if (j >= n) fail("unclosed comment found", int(i + 1));
      out.comments.push_back(line.substr(i + 1, j - i - 1));
      i = j;
      continue;
    }
    if (c == ';') {
      out.comments.push_back(line.substr(i + 1));
      break;
    }
    compact_[m] = c >= 'a' && c <= 'z' ? char(c - 32) : c;
    cols_[m++] = int(i + 1);
  }

  const std::string& s = compact_;
  size_t i = 0;
  if (m > 0 && s[0] == '/') {
    out.blockDelete = true;
    i = 1;
  }
  if (i < m && s[i] == '%') {
    out.percent = true;
    return;
  }
  int depth = 0;
  int oWordAt = -1;  // token index of an 'O' word whose label was just read
  auto push = [&](TokenKind k, uint8_t code, size_t at) -> Token& {
    out.tokens.push_back(Token{k, code, cols_[at], 0.0, {}});
    return out.tokens.back();
  };
  size_t runEnd = 0;  // end of the letter run last scanned: a run is scanned once, not per letter
  while (i < m) {
    const char c = s[i];
    const size_t start = i;
    if (isUpper(c)) {
      size_t j = i;
      if (i < runEnd) {
        j = runEnd;
      } else {
        while (j < m && isUpper(s[j])) ++j;
        runEnd = j;
      }
      std::string_view run(s.data() + i, j - i);
      if (depth > 0) {
        int op = lookup(kOps, run);
        if (op >= 0) {
          push(TokenKind::Operator, uint8_t(op), start);
          i = j;
          continue;
        }
        int fn = lookup(kFuncs, run);
        if (fn >= 0) {
          push(TokenKind::Function, uint8_t(fn), start);
          i = j;
          continue;
        }
        fail("unknown operator or function '" + std::string(run) + "'", cols_[start]);
      }
      if (oWordAt >= 0 && int(out.tokens.size()) == oWordAt + 2) {
        int kw = lookup(kKeywords, run);
        if (kw >= 0) {
          push(TokenKind::Keyword, uint8_t(kw), start);
          i = j;
          continue;
        }
      }
      if (j < m && s[j] == '[' && run.size() > 1) {
        // A unary function as a word value outside brackets ("X SIN[30]"), as LinuxCNC allows;
        // the letter before it is the word.
        // Only the last 6 letters can start a function name (EXISTS is the longest): linear
        // time on a long run of letters.
        for (size_t k = run.size() > 7 ? run.size() - 6 : 1; k < run.size(); ++k) {
          int fn = lookup(kFuncs, run.substr(k));
          if (fn >= 0) {
            for (size_t w = 0; w < k; ++w) push(TokenKind::Word, uint8_t(s[i + w]), i + w);
            push(TokenKind::Function, uint8_t(fn), i + k);
            i = j;
            goto next;
          }
        }
      }
      push(TokenKind::Word, uint8_t(c), start);
      if (c == 'O') oWordAt = int(out.tokens.size()) - 1;
      ++i;
      continue;
    }
    if (isDigit(c) || c == '.') {
      size_t j = i;
      while (j < m && isDigit(s[j])) ++j;
      if (j < m && s[j] == '.') {
        ++j;
        while (j < m && isDigit(s[j])) ++j;
      }
      if (j - i == 1 && c == '.') fail("bad number format", cols_[start]);
      double v = 0;
      // Fast exact path: up to 15 significant digits, mantissa / 10^k is correctly rounded
      // (both exact doubles, one division); longer numbers go through from_chars.
      uint64_t mant = 0;
      int digits = 0, frac = -1;
      for (size_t k = i; k < j; ++k) {
        if (s[k] == '.') {
          frac = 0;
          continue;
        }
        if (digits > 0 || s[k] != '0') ++digits;
        mant = mant * 10 + uint64_t(s[k] - '0');
        if (frac >= 0) ++frac;
      }
      if (digits <= 15 && frac <= 22) {
        static constexpr double kPow10[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                              1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                              1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
        v = frac > 0 ? double(mant) / kPow10[frac] : double(mant);
      } else {
        auto r = std::from_chars(s.data() + i, s.data() + j, v, std::chars_format::fixed);
        if (r.ec != std::errc() || r.ptr != s.data() + j) fail("bad number format", cols_[start]);
      }
      push(TokenKind::Number, 0, start).value = v;
      i = j;
      continue;
    }
    switch (c) {
      case '@':  // LinuxCNC polar distance / angle words
        push(TokenKind::Word, uint8_t('Z' + 1), start);
        ++i;
        continue;
      case '^':
        push(TokenKind::Word, uint8_t('Z' + 2), start);
        ++i;
        continue;
      case '#':
        push(TokenKind::Hash, 0, start);
        ++i;
        continue;
      case '<': {
        size_t j = i + 1;
        while (j < m && s[j] != '>') ++j;
        if (j >= m) fail("unclosed parameter name", cols_[start]);
        if (j == i + 1) fail("empty parameter name", cols_[start]);
        push(TokenKind::Name, 0, start).text = std::string_view(s.data() + i + 1, j - i - 1);
        i = j + 1;
        continue;
      }
      case '[':
        ++depth;
        push(TokenKind::LBracket, 0, start);
        ++i;
        continue;
      case ']':
        if (depth == 0) fail("unbalanced ']'", cols_[start]);
        --depth;
        push(TokenKind::RBracket, 0, start);
        ++i;
        continue;
      case '=':
        push(TokenKind::Equals, 0, start);
        ++i;
        continue;
      case '+':
        push(TokenKind::Operator, uint8_t(Op::Add), start);
        ++i;
        continue;
      case '-':
        push(TokenKind::Operator, uint8_t(Op::Sub), start);
        ++i;
        continue;
      case '*':
        if (i + 1 < m && s[i + 1] == '*') {
          push(TokenKind::Operator, uint8_t(Op::Pow), start);
          i += 2;
        } else {
          push(TokenKind::Operator, uint8_t(Op::Mul), start);
          ++i;
        }
        continue;
      case '/':
        push(TokenKind::Operator, uint8_t(Op::Div), start);
        ++i;
        continue;
      default:
        fail(std::string("bad character '") + c + "' used", cols_[start]);
    }
  next:;
  }
  if (depth != 0) fail("unbalanced '['", m > 0 ? cols_[m - 1] : 1);
}

}  // namespace voxcam::gcode
