#include "gcode/tool_table.h"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "core/errors.h"

namespace voxcam::gcode {

std::map<int, ToolDef> parseToolTable(const std::string& text, const std::string& path) {
  std::map<int, ToolDef> out;
  std::istringstream in(text);
  int lineNo = 0;
  for (std::string line; std::getline(in, line);) {
    ++lineNo;
    const size_t semi = line.find(';');
    const std::string comment = semi == std::string::npos ? "" : line.substr(semi + 1);
    if (semi != std::string::npos) line.resize(semi);
    std::istringstream words(line);
    ToolDef t;
    bool haveT = false;
    for (std::string w; words >> w;) {
      const char c = char(std::toupper(static_cast<unsigned char>(w[0])));
      char* end = nullptr;
      const double v = std::strtod(w.c_str() + 1, &end);
      if (w.size() < 2 || *end != '\0' || !std::isfinite(v))
        throw InputError("tool table: '" + w + "' is not a letter and a number",
                         SourceLocation{path, lineNo, 0});
      if (c == 'T') {
        if (v < 0 || v != std::floor(v))
          throw InputError("tool table: T must be a whole number >= 0",
                           SourceLocation{path, lineNo, 0});
        t.number = int(v);
        haveT = true;
      } else if (c == 'D') {
        if (v < 0)
          throw InputError("tool table: negative diameter", SourceLocation{path, lineNo, 0});
        t.diameter = v;
      } else if (c == 'Z') {
        t.lengthOffset = v;
      }
    }
    if (!haveT) {
      if (words.str().find_first_not_of(" \t\r") != std::string::npos)
        throw InputError("tool table: entry without a T word", SourceLocation{path, lineNo, 0});
      continue;  // blank or comment-only
    }
    t.description = comment;
    out[t.number] = t;
  }
  return out;
}

std::map<int, ToolDef> readToolTable(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError("cannot open tool table", SourceLocation{path, 0, 0});
  std::stringstream s;
  s << f.rdbuf();
  return parseToolTable(s.str(), path);
}

}  // namespace voxcam::gcode
