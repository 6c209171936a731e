#include "render/job_common.h"

#include <fstream>

#include "core/errors.h"
#include "gcode/interpreter.h"

namespace voxcam::render::detail {

nlohmann::json readJsonFile(const std::string& path) {
  std::ifstream f(path);
  if (!f)
    throw InputError("cannot open metrics (is this a verify/simulate output directory?)", path);
  try {
    return nlohmann::json::parse(f);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(std::string("bad JSON: ") + e.what(), path);
  }
}

std::string jsonString(const nlohmann::json& j, const char* key) {
  return j.is_object() && j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : "";
}

ToolpathLines loadToolpath(const std::string& gcodePath, const std::string& unitsIn,
                           double chordTol) {
  gcode::InterpreterOptions io;
  io.defaultUnits = unitsIn == "inch" ? gcode::Units::Inch : gcode::Units::Mm;
  io.onWarning = [](const gcode::Diagnostic&) {};
  gcode::Interpreter interp(io);
  gcode::MoveCollector moves;
  interp.runFile(gcodePath, moves);
  return toolpathLines(moves.moves, chordTol);
}

}  // namespace voxcam::render::detail
