#pragma once
// LinuxCNC expressions over lexer tokens: `[ … ]` with + - * / MOD ** AND OR XOR EQ NE GT GE LT
// LE (LinuxCNC precedence, left to right), unary functions ABS ACOS ASIN ATAN (ATAN[y]/[x]) COS
// EXP FIX FUP LN ROUND SIN SQRT TAN EXISTS (degrees), numbered #n and named #<name> parameters.
#include <string>
#include <string_view>
#include <vector>

#include "gcode/lexer.h"

namespace voxcam::gcode {

// Where parameter values come from while a line is read (values before the line's assignments).
class ParameterSource {
 public:
  virtual ~ParameterSource() = default;
  virtual double numbered(int index, int col) = 0;       // throws InputError if out of range
  virtual double named(std::string_view name, int col) = 0;  // throws InputError if unset
  virtual bool exists(std::string_view name) = 0;
};

// Reads values from tokens[pos…], advancing pos. Errors are InputError at file:line:col.
class ExpressionReader {
 public:
  ExpressionReader(const std::vector<Token>& tokens, ParameterSource& params,
                   const std::string& file, int line)
      : t_(tokens), params_(params), file_(file), line_(line) {}
  // A "real value" as LinuxCNC reads one after a word letter: number, signed value, #param,
  // [expression] or unary function.
  double readValue(size_t& pos);
  // `[ … ]` starting at tokens[pos] (which must be '[').
  double readBracketed(size_t& pos);
  // After '#': the parameter index or name; returns true and sets name for #<name>.
  bool readParameterRef(size_t& pos, int& index, std::string_view& name);

 private:
  [[noreturn]] void fail(const std::string& msg, size_t pos) const;
  double apply(Op op, double a, double b, size_t pos) const;
  double function(Func f, size_t& pos);

  const std::vector<Token>& t_;
  ParameterSource& params_;
  const std::string& file_;
  int line_;
};

// Evaluates one expression text such as "[1+2*3]" with the given parameters (tests, tools).
double evaluateExpression(std::string_view text, ParameterSource& params);

}  // namespace voxcam::gcode
