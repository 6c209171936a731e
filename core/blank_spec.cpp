#include "core/blank_spec.h"

#include <string_view>
#include <vector>

#include "core/errors.h"
#include "core/units.h"

namespace voxcam {

namespace {

std::vector<std::string_view> splitCommas(std::string_view s) {
  std::vector<std::string_view> out;
  size_t start = 0;
  while (true) {
    const size_t comma = s.find(',', start);
    out.push_back(
        s.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

}  // namespace

Aabb BlankSpec::bounds() const {
  switch (kind) {
    case Box:
      return box;
    case Cylinder: {
      Aabb b;
      b.min = Vec3d(x0, -radius, -radius);
      b.max = Vec3d(x1, radius, radius);
      return b;
    }
    case Mesh:
      break;
  }
  return Aabb{};
}

BlankSpec BlankSpec::parse(const std::string& spec) {
  const std::string prefix = "blank '" + spec + "': ";
  if (spec.empty())
    throw InputError(
        "blank '': empty blank spec (box:x0,y0,z0,x1,y1,z1 | cyl:x0,x1,radius | mesh path)");
  const std::string_view sv(spec);
  BlankSpec b;
  try {
    if (sv.starts_with("box:")) {
      const auto parts = splitCommas(sv.substr(4));
      if (parts.size() != 6)
        throw InputError("box needs 6 numbers x0,y0,z0,x1,y1,z1, got " +
                         std::to_string(parts.size()));
      static const char* kNames[] = {"x0", "y0", "z0", "x1", "y1", "z1"};
      double v[6];
      for (int i = 0; i < 6; ++i) v[i] = parseNumber(parts[i], kNames[i]);
      b.kind = Box;
      b.box.min = Vec3d(v[0], v[1], v[2]);
      b.box.max = Vec3d(v[3], v[4], v[5]);
      for (int a = 0; a < 3; ++a) {
        if (!(v[a + 3] > v[a]))
          throw InputError(std::string(kNames[a + 3]) + " = " + formatNumber(v[a + 3]) +
                           (v[a + 3] == v[a] ? " equals " : " is below ") + kNames[a] + " = " +
                           formatNumber(v[a]) + " (the box must have a positive size)");
      }
    } else if (sv.starts_with("cyl:")) {
      const auto parts = splitCommas(sv.substr(4));
      if (parts.size() != 3)
        throw InputError("cyl needs 3 numbers x0,x1,radius, got " + std::to_string(parts.size()));
      b.kind = Cylinder;
      b.x0 = parseNumber(parts[0], "x0");
      b.x1 = parseNumber(parts[1], "x1");
      b.radius = parseNumber(parts[2], "radius");
      if (!(b.x1 > b.x0))
        throw InputError("x1 = " + formatNumber(b.x1) + " must exceed x0 = " + formatNumber(b.x0));
      if (!(b.radius > 0)) throw InputError("radius " + formatNumber(b.radius) + " must be > 0");
    } else {
      b.kind = Mesh;
      b.meshPath = spec;
    }
  } catch (const InputError& e) {
    throw InputError(prefix + e.what());
  }
  return b;
}

std::string BlankSpec::describe() const {
  auto vec = [](const Vec3d& v) {
    return formatNumber(v.x()) + "," + formatNumber(v.y()) + "," + formatNumber(v.z());
  };
  switch (kind) {
    case Box:
      return "box " + vec(box.min) + " .. " + vec(box.max);
    case Cylinder:
      return "cylinder x " + formatNumber(x0) + ".." + formatNumber(x1) + " r " +
             formatNumber(radius);
    case Mesh:
      return "mesh " + meshPath;
  }
  return {};
}

}  // namespace voxcam
