#pragma once
// Pieces the render and report jobs share (render/ internal).
#include <nlohmann/json.hpp>
#include <string>

#include "render/scene_build.h"

namespace voxcam::render::detail {

// Parses a JSON file; throws InputError naming the path.
nlohmann::json readJsonFile(const std::string& path);
// String member or "".
std::string jsonString(const nlohmann::json& j, const char* key);
// Interprets the program (warnings silenced) and returns its toolpath lines; arcs linearised to
// `chordTol` mm. Throws InputError from the interpreter.
ToolpathLines loadToolpath(const std::string& gcodePath, const std::string& unitsIn,
                           double chordTol);

}  // namespace voxcam::render::detail
