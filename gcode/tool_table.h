#pragma once
// A LinuxCNC tool table (`--tool-table tool.tbl`): one tool a line, "T<n> P<pocket> D<diameter>
// Z<length offset> ; comment", words in any order, X/Y/A… offsets and I/J/Q (lathe) ignored;
// lengths in mm (a machine in inches: multiply before). G43 H<n> takes Z as the tool length
// offset (the gauge length, so a tool with a holder gets its stick-out from it) and G41/G42 D<n>
// the diameter. Throws InputError naming the file and line for a malformed entry.
#include <map>
#include <string>

#include "gcode/interpreter.h"

namespace voxcam::gcode {

std::map<int, ToolDef> readToolTable(const std::string& path);
std::map<int, ToolDef> parseToolTable(const std::string& text, const std::string& path);

}  // namespace voxcam::gcode
