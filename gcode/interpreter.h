#pragma once
// RS-274/NGC interpreter: text -> lexer -> parser (blocks) -> modal state -> canonical Moves.
// Streams into a MoveSink so memory does not grow with the file. LinuxCNC is the reference;
// `Dialect::Fanuc` switches the places where Fanuc and LinuxCNC disagree.
#include <functional>
#include <istream>
#include <map>
#include <string>
#include <vector>

#include "gcode/move.h"

namespace voxcam::gcode {

enum class Units { Mm, Inch };
enum class Dialect { LinuxCNC, Fanuc, Grbl };

// A tool as a program's header comment or a tool table describes it (mm).
struct ToolDef {
  int number = 0;
  double diameter = 0;
  double cornerRadius = 0;     // 0 flat; diameter/2 ball
  double taperAngleDeg = 0;    // included angle for vee/drill, 0 none
  double fluteLength = 0;      // 0 unknown
  double lengthOffset = 0;     // for G43 H
  std::string description;     // the source text
  std::string spec() const;    // as a TOOL string of INTERFACES.md ("ball:6", "bull:10:1" …)
};

struct Diagnostic {
  std::string file;
  int line = 0, col = 0;
  std::string message;
};

struct InterpreterOptions {
  Units defaultUnits = Units::Mm;          // --units-in: the machine's power-on units
  Dialect dialect = Dialect::LinuxCNC;
  std::map<int, ToolDef> toolTable;        // overrides header comments; used by G43 H
  double arcTolerance = 1e-3;              // relative/absolute radius mismatch allowed, mm
  // Where the tool is before the first move (machine start state), program frame, mm.
  Vec4d startPosition = Vec4d::Zero();
  std::function<void(const Diagnostic&)> onWarning;  // default: print to stderr
};

class Interpreter {
 public:
  explicit Interpreter(InterpreterOptions opts = {});
  ~Interpreter();
  // Interprets a whole program. Throws InputError (file:line:col) on the first error; moves
  // before it have been sent to the sink.
  void run(std::istream& in, const std::string& fileName, MoveSink& sink);
  void runFile(const std::string& path, MoveSink& sink);
  // Tools found in header comments (Fusion "(T1 D=6 CR=3 …)", FreeCAD, CAMotics) so far.
  const std::map<int, ToolDef>& headerTools() const;
  const std::vector<Diagnostic>& warnings() const;
  size_t linesRead() const;

 private:
  struct Impl;
  Impl* impl_;
};

// Convenience: the whole program as a list.
MoveList interpretFile(const std::string& path, const InterpreterOptions& opts = {});
MoveList interpretString(const std::string& text, const InterpreterOptions& opts = {});

}  // namespace voxcam::gcode
