#include "gcode/expression.h"

#include <cmath>

#include "core/errors.h"
#include "core/math.h"

namespace voxcam::gcode {
namespace {

// LinuxCNC's operator precedence (interp_read.cc precedence()): higher binds tighter.
int precedence(Op op) {
  switch (op) {
    case Op::Pow: return 6;
    case Op::Mul: case Op::Div: case Op::Mod: return 5;
    case Op::Add: case Op::Sub: return 4;
    case Op::Eq: case Op::Ne: case Op::Gt: case Op::Ge: case Op::Lt: case Op::Le: return 3;
    case Op::And: case Op::Or: case Op::Xor: return 2;
  }
  return 0;
}

constexpr double kToleranceEqual = 0.0001;  // LinuxCNC TOLERANCE_EQUAL for EQ / NE

}  // namespace

void ExpressionReader::fail(const std::string& msg, size_t pos) const {
  int col = pos < t_.size() ? t_[pos].col : (t_.empty() ? 0 : t_.back().col);
  throw InputError(msg, SourceLocation{file_, line_, col});
}

double ExpressionReader::apply(Op op, double a, double b, size_t pos) const {
  switch (op) {
    case Op::Add: return a + b;
    case Op::Sub: return a - b;
    case Op::Mul: return a * b;
    case Op::Div:
      if (b == 0.0) fail("attempt to divide by zero", pos);
      return a / b;
    case Op::Mod: {
      if (b == 0.0) fail("attempt to divide by zero", pos);
      double r = std::fmod(a, b);
      if (r < 0.0) r += std::fabs(b);  // LinuxCNC: the result has the sign of +|b|
      return r;
    }
    case Op::Pow:
      if (a < 0.0 && std::floor(b) != b)
        fail("attempt to raise negative to non-integer power", pos);
      return std::pow(a, b);
    case Op::And: return (a == 0.0 || b == 0.0) ? 0.0 : 1.0;
    case Op::Or: return (a != 0.0 || b != 0.0) ? 1.0 : 0.0;
    case Op::Xor: return ((a == 0.0) != (b == 0.0)) ? 1.0 : 0.0;
    case Op::Eq: return std::fabs(a - b) < kToleranceEqual ? 1.0 : 0.0;
    case Op::Ne: return std::fabs(a - b) >= kToleranceEqual ? 1.0 : 0.0;
    case Op::Gt: return a > b ? 1.0 : 0.0;
    case Op::Ge: return a >= b ? 1.0 : 0.0;
    case Op::Lt: return a < b ? 1.0 : 0.0;
    case Op::Le: return a <= b ? 1.0 : 0.0;
  }
  return 0.0;
}

bool ExpressionReader::readParameterRef(size_t& pos, int& index, std::string_view& name) {
  if (pos >= t_.size()) fail("missing parameter number after '#'", pos);
  const Token& tk = t_[pos];
  if (tk.kind == TokenKind::Name) {
    name = tk.text;
    ++pos;
    return true;
  }
  double v = readValue(pos);  // "##1", "#[1+2]" and "#1" all allowed
  double r = std::round(v);
  if (std::fabs(v - r) > 1e-6) fail("parameter number is not an integer", pos - 1);
  // Range before the conversion: a double outside int's range is undefined behaviour (fuzz
  // finding); the interpreter reports the range for numbers that fit.
  if (!(std::fabs(r) < 1e9)) fail("parameter number out of range", pos - 1);
  index = int(r);
  return false;
}

double ExpressionReader::function(Func f, size_t& pos) {
  const size_t at = pos - 1;
  if (pos >= t_.size() || t_[pos].kind != TokenKind::LBracket)
    fail("left bracket missing after function name", pos);
  if (f == Func::Exists) {
    ++pos;
    if (pos + 2 > t_.size() || t_[pos].kind != TokenKind::Hash ||
        t_[pos + 1].kind != TokenKind::Name)
      fail("EXISTS needs a named parameter: EXISTS[#<name>]", pos);
    bool e = params_.exists(t_[pos + 1].text);
    pos += 2;
    if (pos >= t_.size() || t_[pos].kind != TokenKind::RBracket) fail("right bracket missing", pos);
    ++pos;
    return e ? 1.0 : 0.0;
  }
  double v = readBracketed(pos);
  switch (f) {
    case Func::Abs: return std::fabs(v);
    case Func::Acos:
      if (v < -1.0 || v > 1.0) fail("argument to ACOS out of range", at);
      return radToDeg(std::acos(v));
    case Func::Asin:
      if (v < -1.0 || v > 1.0) fail("argument to ASIN out of range", at);
      return radToDeg(std::asin(v));
    case Func::Atan: {
      if (pos + 1 < t_.size() && t_[pos].kind == TokenKind::Operator &&
          Op(t_[pos].code) == Op::Div && t_[pos + 1].kind == TokenKind::LBracket) {
        ++pos;
        double x = readBracketed(pos);
        return radToDeg(std::atan2(v, x));
      }
      fail("ATAN needs the form ATAN[y]/[x]", at);
    }
    case Func::Cos: return std::cos(degToRad(v));
    case Func::Exp: return std::exp(v);
    case Func::Fix: return std::floor(v);
    case Func::Fup: return std::ceil(v);
    case Func::Ln:
      if (v <= 0.0) fail("zero or negative argument to LN", at);
      return std::log(v);
    case Func::Round: return double(static_cast<long long>(v + (v < 0.0 ? -0.5 : 0.5)));
    case Func::Sin: return std::sin(degToRad(v));
    case Func::Sqrt:
      if (v < 0.0) fail("negative argument to SQRT", at);
      return std::sqrt(v);
    case Func::Tan: return std::tan(degToRad(v));
    case Func::Exists: break;
  }
  return 0.0;
}

double ExpressionReader::readValue(size_t& pos) {
  if (pos >= t_.size()) fail("missing value", pos);
  const Token& tk = t_[pos];
  switch (tk.kind) {
    case TokenKind::Number: ++pos; return tk.value;
    case TokenKind::LBracket: return readBracketed(pos);
    case TokenKind::Hash: {
      ++pos;
      int index = 0;
      std::string_view name;
      if (readParameterRef(pos, index, name)) return params_.named(name, tk.col);
      return params_.numbered(index, tk.col);
    }
    case TokenKind::Operator:
      if (Op(tk.code) == Op::Sub) { ++pos; return -readValue(pos); }
      if (Op(tk.code) == Op::Add) { ++pos; return readValue(pos); }
      break;
    case TokenKind::Function: {
      ++pos;
      return function(Func(tk.code), pos);
    }
    default: break;
  }
  fail("bad value: expected a number, parameter, [expression] or function", pos);
}

double ExpressionReader::readBracketed(size_t& pos) {
  if (pos >= t_.size() || t_[pos].kind != TokenKind::LBracket) fail("expected '['", pos);
  ++pos;
  // Operator-precedence evaluation with explicit stacks (LinuxCNC read_real_expression).
  double values[32];
  Op ops[32];
  size_t opPos[32];
  int nv = 0, no = 0;
  values[nv++] = readValue(pos);
  for (;;) {
    if (pos >= t_.size()) fail("right bracket missing", pos);
    const Token& tk = t_[pos];
    bool close = tk.kind == TokenKind::RBracket;
    if (!close && tk.kind != TokenKind::Operator) fail("expected an operator or ']'", pos);
    int prec = close ? 1 : precedence(Op(tk.code));
    while (no > 0 && prec <= precedence(ops[no - 1])) {
      double b = values[--nv];
      double a = values[--nv];
      values[nv++] = apply(ops[no - 1], a, b, opPos[no - 1]);
      --no;
    }
    if (close) {
      ++pos;
      return values[0];
    }
    if (no >= 31 || nv >= 31) fail("expression too complex", pos);
    opPos[no] = pos;
    ops[no++] = Op(tk.code);
    ++pos;
    values[nv++] = readValue(pos);
  }
}

double evaluateExpression(std::string_view text, ParameterSource& params) {
  Lexer lexer;
  LexedLine lexed;
  static const std::string kFile = "<expression>";
  lexer.lex(text, kFile, 1, lexed);
  ExpressionReader reader(lexed.tokens, params, kFile, 1);
  size_t pos = 0;
  double v = reader.readValue(pos);
  if (pos != lexed.tokens.size()) throw InputError("trailing text after expression", kFile);
  return v;
}

}  // namespace voxcam::gcode
