#pragma once
// Parser: lexed line -> Block (the words of one line, G and M codes sorted into LinuxCNC's modal
// groups, parameter assignments, an O-word command). Values are evaluated while reading, with
// parameters as they were before the line (LinuxCNC: read all, then assign).
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "gcode/expression.h"
#include "gcode/lexer.h"

namespace voxcam::gcode {

// G codes are stored as ten times their number (G59.3 -> 593, G91.1 -> 911).
constexpr int kNoCode = -1;
enum GGroup : int {
  kGNonModal = 0, kGMotion = 1, kGPlane = 2, kGDistance = 3, kGArcDistance = 4, kGFeedMode = 5,
  kGUnits = 6, kGCutterComp = 7, kGToolLength = 8, kGRetract = 10, kGCoordSys = 12,
  kGPathControl = 13, kGSpindleMode = 14, kGLatheDiameter = 15, kGGroupCount = 16
};
enum MGroup : int {
  kMStop = 4, kMToolChange = 6, kMSpindle = 7, kMCoolant = 8, kMOverride = 9, kMUser = 10,
  kMOther = 11, kMGroupCount = 12
};

// LinuxCNC polar coordinate words '@' (distance) and '^' (angle) are stored after 'Z'.
constexpr char kPolarDistanceLetter = 'Z' + 1;
constexpr char kPolarAngleLetter = 'Z' + 2;

// Modal group of a G code (x10), or -1 when LinuxCNC does not know it.
int gCodeGroup(int code10);
// Modal group of an M code, or -1 when unknown.
int mCodeGroup(int code);

struct ParamAssign {
  int index = 0;           // numbered, when name is empty
  std::string name;        // named (upper-case), else empty
  double value = 0;
  int col = 0;
};

struct OWord {
  bool present = false;
  std::string label;        // "100" or "<NAME>"-less upper-case name
  OKeyword keyword = OKeyword::Sub;
  bool hasValue = false;    // an expression follows (if/while/repeat/return/endsub)
  double value = 0;
  std::vector<double> args; // call arguments
  int col = 0;
};

struct Block {
  int line = 0;
  bool blockDelete = false;
  bool percent = false;
  uint32_t has = 0;                     // bit (letter - 'A') for each word present (+@ ^)
  std::array<double, 28> value{};       // word values (not G, M; O handled separately)
  std::array<int, 28> col{};            // word columns
  std::array<int, kGGroupCount> g{};    // code x10 or kNoCode
  std::array<int, kGGroupCount> gCol{};
  std::array<int, kMGroupCount> m{};
  std::array<int, kMGroupCount> mCol{};
  bool mistAndFlood = false;            // M7 and M8 in one block (LinuxCNC allows it)
  std::vector<std::pair<int, int>> unknownM;  // (code, col) of M codes LinuxCNC does not know
  std::vector<ParamAssign> assigns;
  OWord oword;
  const std::vector<std::string_view>* comments = nullptr;

  bool hasWord(char letter) const { return (has >> (letter - 'A')) & 1u; }
  double word(char letter) const { return value[size_t(letter - 'A')]; }
  int wordCol(char letter) const { return col[size_t(letter - 'A')]; }
  bool empty() const;
};

class Parser {
 public:
  // Builds `out` from one lexed line. Throws InputError (file:line:col) for duplicate words,
  // modal-group conflicts ("G1 and G2 are both in modal group 1"), unknown G codes and
  // malformed values. Unknown M codes are kept in group kMOther for the interpreter to warn.
  void parse(const LexedLine& lexed, const std::string& file, int line, ParameterSource& params,
             Block& out);
};

// Formats a G code stored x10 ("G59.3", "G1").
std::string gCodeName(int code10);

}  // namespace voxcam::gcode
