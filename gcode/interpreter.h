#pragma once
// RS-274/NGC interpreter: text -> lexer -> parser (blocks) -> modal state -> canonical Moves.
// Streams into a MoveSink so memory does not grow with the file. LinuxCNC is the reference;
// `Dialect::Fanuc` switches the places where Fanuc and LinuxCNC disagree.
#include <cstdint>
#include <functional>
#include <istream>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/math.h"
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
  std::map<int, ToolDef> toolTable;        // overrides header comments; used by G43 H and
                                           // G41/G42 D
  // G41/G42 D<n> (or the loaded tool) take the diameter (mm) of tool n from, in order:
  // toolTable, cutterDiameters (the CLI's --tool T<n>=…: the cutter that is simulated),
  // compDiameter when > 0 (a single --tool, for every number), the program's header comments;
  // none of them: an error naming the tool.
  std::map<int, double> cutterDiameters;
  double compDiameter = 0;
  // Centre-format arcs: start/end radius mismatch allowed, mm — at least LinuxCNC's own
  // (0.0028 in / 0.028 mm), and only an error when the relative mismatch also exceeds 0.1 %.
  double arcTolerance = 1e-3;
  // Where the tool is before the first move (machine start state), program frame, mm.
  Vec4d startPosition = Vec4d::Zero();
  std::function<void(const Diagnostic&)> onWarning;  // default: print to stderr
  // o-word loop iterations (while/do/repeat jumps back) in the whole program before it is
  // refused as an endless loop (LinuxCNC itself would hang).
  uint64_t maxLoopIterations = 10'000'000;
  // Folders searched, after the program's own, for the file name.ngc of an o<name> call that
  // the program does not define (LinuxCNC's SUBROUTINE_PATH; the CLI's --subroutine-path).
  std::vector<std::string> subroutinePath;
};

// Machine start state (documented contract):
//  * the tool tip is at opts.startPosition (default X0 Y0 Z0 A0, mm/deg), all work offsets
//    (G54..G59.3, G92) are zero, so program and machine frames coincide until the program sets
//    an offset; every Move is in that frame (INTERFACES.md);
//  * the first motion of the program (whatever its kind) carries Move::fromUnknown = true:
//    its `from` is only assumed; a simulator must not remove material along it;
//  * modes: G17, opts.defaultUnits (G21 by default), G90, G91.1, G94, G54, G40, G49, G99,
//    motion G80 for LinuxCNC (bare axis words before a G0/G1 are an error, as in LinuxCNC),
//    G0 for Fanuc and Grbl; feed 0 (a G1 before any F is an error), spindle stopped, tool 0.
//  * parameters #5161-#5169 (G28 home), #5181-#5189 (G30), #5211-#5219 (G92) and
//    #5221-#5389 (G54..G59.3) are kept in mm / degrees; all start at 0.
// Rapids carry feed 0. Arcs: Move::center holds the centre in the plane and the start's value
// on the normal axis; turns = P - 1.
// Cutter radius compensation G40/G41/G42/G41.1/G42.1 follows LinuxCNC (gcode/cutter_comp.h):
// the moves are the compensated tool-centre path, each with the line that commanded it.
// Unsupported (clear InputError): U/V/W, G33,
// G76, G84, G86-G88, G95, G10 L2 R rotation, NURBS; M98/M99 Fanuc subprograms.
class Interpreter {
 public:
  explicit Interpreter(InterpreterOptions opts = {});
  ~Interpreter();
  Interpreter(Interpreter&&) noexcept;
  Interpreter& operator=(Interpreter&&) noexcept;
  Interpreter(const Interpreter&) = delete;
  Interpreter& operator=(const Interpreter&) = delete;
  // Interprets a whole program. Throws InputError (file:line:col) on the first error; moves
  // before it have been sent to the sink.
  void run(std::istream& in, const std::string& fileName, MoveSink& sink);
  void runFile(const std::string& path, MoveSink& sink);
  // Tools found in header comments (Fusion "(T1 D=6 CR=3 …)", FreeCAD, CAMotics) so far.
  const std::map<int, ToolDef>& headerTools() const;
  // The stock box (mm) that the program's comments describe (gcode/stock_header.h), if any.
  std::optional<Aabb> headerStock() const;
  const std::vector<Diagnostic>& warnings() const;
  size_t linesRead() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Convenience: the whole program as a list.
MoveList interpretFile(const std::string& path, const InterpreterOptions& opts = {});
MoveList interpretString(const std::string& text, const InterpreterOptions& opts = {});

}  // namespace voxcam::gcode
