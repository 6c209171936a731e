#pragma once
// Tool libraries (`--tool-library FILE`, issue 20): tools with their holders by tool number.
//   * Fusion 360's tool library JSON export: {"data": [{"type": "flat end mill", "unit":
//     "millimeters" | "inches", "geometry": {"DC", "LCF", "LB", "OAL", "SFDM", "RE", "SIG",
//     "TA", "NOF", "shoulder-length"}, "holder": {"segments": [{"height", "lower-diameter",
//     "upper-diameter"}, ...]}, "post-process": {"number": 3}}, ...]}. LB (the length below the
//     holder) is the stick-out, SFDM the shank, LCF the flutes; holder segments from the nose up.
//   * CAMotics' tool table JSON: {"1": {"units": "mm" | "inch", "shape": "cylindrical" |
//     "ballnose" | "snubnose" | "conical", "length": L, "diameter": D, "snub_diameter": d,
//     "angle": deg}, ...} (length: the flutes and the stick-out; no holder).
// Throws InputError naming the file and the JSON path inside it ("data[2].geometry.DC") for a
// malformed file, and the tool ("T3") and field for a bad tool.
#include <map>
#include <string>

#include "core/cutter.h"

namespace voxcam {

std::map<int, Cutter> loadToolLibrary(const std::string& path);
// The same from text; `path` names it in errors.
std::map<int, Cutter> parseToolLibrary(const std::string& text, const std::string& path);

}  // namespace voxcam
