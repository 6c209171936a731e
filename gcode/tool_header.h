#pragma once
// Tool definitions from program header comments, as common posts write them:
//   Fusion   "(T1 D=6 CR=3 - ZMIN=-5 - FLAT END MILL)", "BALL END MILL", "TAPER=118DEG … DRILL"
//   FreeCAD  "(T1 D=3.0 …)" / ";T1 D=3.0", CamBam "( T0 : 1.0 )",
//   others   "( T1 ENDMILL ROUGH , DIAMETER = 0.25 , LENGTH = 3.)".
// Numbers are in the program's units; the interpreter converts inch programs to mm.
#include <string_view>

#include "gcode/interpreter.h"

namespace voxcam::gcode {

// Parses one comment's text (without parentheses). Returns false when it is not a tool
// definition (no leading T<n> with a diameter). Lengths are left in the comment's units.
bool parseToolComment(std::string_view comment, ToolDef& out);

// Multiplies all lengths of a tool by k (inch -> mm: 25.4).
void scaleTool(ToolDef& tool, double k);

}  // namespace voxcam::gcode
