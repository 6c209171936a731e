#pragma once
// The stock (blank) that some posts describe in their header comments, so that `simulate
// --blank auto` can use the programmer's own stock before guessing it from the toolpath:
//   SketchUcam  "(Material Thickness: 3/4")" and "(Material length: 7" X width: 7")": a block
//               from X0 Y0 to length × width, its top at Z0 (SketchUcam's default zero);
//   voxcam      "(stock box:x0,y0,z0,x1,y1,z1)" — the BLANK syntax of INTERFACES.md, mm.
// A length written with an inch mark (7") is inches, with "mm" millimetres, a bare number is in
// the program's units; the interpreter converts to mm.
#include <optional>
#include <string_view>

#include "core/math.h"

namespace voxcam::gcode {

// What one program's header said about its stock, as far as read; lengths in the units named
// by the *Inch flags (true: inches; false with *Bare: the program's units; else mm).
struct StockComment {
  std::optional<double> length, width, thickness;  // SketchUcam: X, Y, Z extents
  bool lengthInch = false, widthInch = false, thicknessInch = false;
  bool lengthBare = false, widthBare = false, thicknessBare = false;
  std::optional<Aabb> box;  // voxcam "(stock box:…)", mm
};

// Reads one comment's text (without parentheses) into `out`, keeping what earlier comments set.
// Returns true when the comment described the stock.
bool parseStockComment(std::string_view comment, StockComment& out);

// The stock box in mm, when the comments described a whole one; `programToMm` converts bare
// numbers (25.4 for an inch program).
std::optional<Aabb> stockBox(const StockComment& s, double programToMm);

}  // namespace voxcam::gcode
