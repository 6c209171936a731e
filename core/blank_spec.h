#pragma once
// The BLANK strings of INTERFACES.md: `box:x0,y0,z0,x1,y1,z1`, `cyl:x0,x1,radius` (axis along X,
// the rotary A axis) or a mesh path. Millimetres.
#include <string>

#include "core/math.h"

namespace voxcam {

struct BlankSpec {
  enum Kind { Box, Cylinder, Mesh };
  Kind kind = Box;
  Aabb box;               // Box: the box itself
  double x0 = 0, x1 = 0;  // Cylinder: extent along X
  double radius = 0;      // Cylinder: radius about the X axis
  std::string meshPath;   // Mesh: path as given (existence is checked by the loader)

  // Box: the box; Cylinder: [x0,x1]×[−r,r]×[−r,r]; Mesh: empty (known only after loading).
  Aabb bounds() const;
  // Parses a BLANK string; anything not starting with "box:" or "cyl:" is a mesh path. Throws
  // InputError naming the spec for bad numbers, a wrong count, inverted or zero-size boxes,
  // x1 ≤ x0 or radius ≤ 0, or an empty string.
  static BlankSpec parse(const std::string& spec);
  std::string describe() const;  // "box 0,0,-10 .. 50,40,0", "cylinder x 0..80 r 12", "mesh a.stl"
};

}  // namespace voxcam
