#pragma once
// RS-274/NGC lexer: one source line -> tokens. Whitespace outside comments is insignificant (as
// in LinuxCNC), letters are case-insensitive, comments `( … )` and `; …` are kept as text for the
// tool-header reader, `%` lines and a leading `/` (block delete) are flagged. LinuxCNC's `#`
// parameters, `[ ]` expressions, operators and functions and O-word keywords become tokens.
// The lexer keeps its buffers between lines, so lexing allocates nothing once warm.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace voxcam::gcode {

enum class TokenKind : uint8_t {
  Word,        // a letter starting a word; code = 'A'..'Z', '@' -> 'Z'+1, '^' -> 'Z'+2
  Number,      // unsigned decimal number; value
  Hash,        // '#'
  Name,        // <name> (after '#' or 'O'); text, upper-cased, blanks removed
  LBracket,    // '['
  RBracket,    // ']'
  Operator,    // code = Op
  Function,    // code = Func
  Equals,      // '='
  Keyword,     // O-word keyword; code = OKeyword
};

enum class Op : uint8_t { Add, Sub, Mul, Div, Mod, Pow, And, Or, Xor, Eq, Ne, Gt, Ge, Lt, Le };
enum class Func : uint8_t {
  Abs, Acos, Asin, Atan, Cos, Exp, Fix, Fup, Ln, Round, Sin, Sqrt, Tan, Exists
};
enum class OKeyword : uint8_t {
  Sub, EndSub, Call, Return, If, ElseIf, Else, EndIf, While, EndWhile, Do, Repeat, EndRepeat,
  Break, Continue
};

struct Token {
  TokenKind kind = TokenKind::Word;
  uint8_t code = 0;
  int col = 0;            // 1-based column in the source line
  double value = 0;       // Number
  std::string_view text;  // Name (points into the lexer's buffer, valid until the next line)
};

struct LexedLine {
  std::vector<Token> tokens;
  std::vector<std::string_view> comments;  // comment texts without delimiters (source case)
  bool blockDelete = false;  // line starts with '/'
  bool percent = false;      // a '%' line (program start/end mark)
};

class Lexer {
 public:
  // Lexes one line (without its line terminator; a trailing '\r' is ignored). Throws InputError
  // (file:line:col) on a bad character or malformed number. `out` views stay valid until the
  // next call.
  void lex(std::string_view line, const std::string& file, int lineNo, LexedLine& out);

 private:
  std::string compact_;      // upper-cased, blanks removed, comments cut out
  std::vector<int> cols_;    // compact_ index -> source column
};

}  // namespace voxcam::gcode
