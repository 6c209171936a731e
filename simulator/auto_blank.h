#pragma once
// `--blank auto[:MARGIN]`: the stock for a bare program, as CAMotics' automatic workpiece does,
// so a user need not guess it. In order of preference:
//   1. the stock the program's header comments describe (gcode/stock_header.h), as written;
//   2. the program's cutting extents: the box swept by the tool over every feed and arc move
//      (tip path widened by the tool's radius), widened by MARGIN mm (default 1) in X and Y and
//      below the deepest cut, with its top at the first cutting move's entry height (the Z from
//      which the first feed move starts: where a post's rapid approach ends, e.g. `G0 Z0` then
//      `G1 Z-1.27`).
// Rapids never widen it: they travel above the stock.
#include <map>
#include <optional>
#include <string>

#include "core/cutter.h"
#include "core/math.h"
#include "gcode/move.h"

namespace voxcam::simulator {

struct AutoBlank {
  std::string spec;     // the resolved BLANK string, "box:x0,y0,z0,x1,y1,z1" (mm)
  std::string source;   // "header" (the program's comments) or "toolpath" (cutting extents)
  double marginMm = 0;  // toolpath only
  int entryLine = 0;    // toolpath only: the source line of the first cutting move
  double topZ = 0;      // the box's top, mm
};

// True for "auto" and "auto:MARGIN".
bool isAutoBlank(const std::string& blank);
// The margin of "auto[:MARGIN]" in mm (1 when not given). Throws InputError for a bad or negative
// margin.
double autoBlankMargin(const std::string& blank);

// The blank for `moves` as described above; `tools` gives the radii (-1: one tool for all),
// `headerStock` what the comments said. Throws InputError naming `where` (the program) when the
// program has no cutting move, turns the rotary axis (give a cyl: blank), or cuts nothing below
// its entry height.
AutoBlank resolveAutoBlank(const std::string& blank, const gcode::MoveList& moves,
                           const std::map<int, Cutter>& tools,
                           const std::optional<Aabb>& headerStock, const std::string& where);

}  // namespace voxcam::simulator
