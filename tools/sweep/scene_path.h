#pragma once
// Key paths into a scene document, as a sweep names what it varies: "operations[1].stepover",
// "tools.T2", "simulation.voxel". Objects on the way are created when absent (a sweep may set
// "machine.feed" on a scene without "machine"); array elements must exist. The scene parser then
// checks the result like any scene, so a misspelt key is refused by its own name.
#include <nlohmann/json.hpp>
#include <string>
#include <variant>
#include <vector>

namespace voxcam::sweep {

// One step of a path: an object key or an array index.
using PathStep = std::variant<std::string, size_t>;

// Splits "operations[1].stepover" into {"operations", 1, "stepover"}. Throws InputError naming
// the path for empty keys, unbalanced brackets or a non-numeric index.
std::vector<PathStep> parseKeyPath(const std::string& path);
// Sets the value at `path` in `doc`. Throws InputError ("<path>: ...") when a step meets a
// non-object where a key is wanted, a non-array where an index is, or an index past the end.
void setAtPath(nlohmann::json& doc, const std::string& path, const nlohmann::json& value);
// The value at a dotted metrics path ("scallop.max_mm"); nullptr when any step is absent.
const nlohmann::json* findAtPath(const nlohmann::json& doc, const std::string& path);

}  // namespace voxcam::sweep
