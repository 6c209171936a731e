#include "gcode/stock_header.h"

#include <cctype>
#include <charconv>
#include <cmath>
#include <string>

#include "core/blank_spec.h"
#include "core/errors.h"

namespace voxcam::gcode {

namespace {

constexpr double kMmPerInch = 25.4;

std::string lower(std::string_view s) {
  std::string o(s);
  for (char& c : o) c = char(std::tolower(static_cast<unsigned char>(c)));
  return o;
}

void skipSpaces(std::string_view s, size_t& i) {
  while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
}

bool readDouble(std::string_view s, size_t& i, double& v) {
  const char* b = s.data() + i;
  const auto r = std::from_chars(b, s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr == b) return false;
  i += size_t(r.ptr - b);
  return true;
}

// A length as SketchUcam writes it: "3/4\"", "1 1/2\"", "0.75\"", "19.05mm", "7". Sets `inch`
// for an inch mark, `bare` for no unit at all.
bool readLength(std::string_view s, size_t& i, double& v, bool& inch, bool& bare) {
  skipSpaces(s, i);
  double a = 0;
  if (!readDouble(s, i, a)) return false;
  v = a;
  size_t j = i;
  skipSpaces(s, j);
  // "1 1/2": a whole number then a fraction; "3/4": a fraction alone.
  double num = 0, den = 0;
  size_t k = j;
  if (k < s.size() && s[k] == '/') {
    ++k;
    if (!readDouble(s, k, den) || !(den > 0)) return false;
    v = a / den;
    i = k;
  } else if (k > i && readDouble(s, k, num) && k < s.size() && s[k] == '/') {
    ++k;
    if (!readDouble(s, k, den) || !(den > 0)) return false;
    v = a + num / den;
    i = k;
  }
  skipSpaces(s, i);
  inch = i < s.size() && s[i] == '"';
  const bool mm = s.substr(i, 2) == "mm" || s.substr(i, 2) == "MM";
  if (inch) ++i;
  if (mm) i += 2;
  bare = !inch && !mm;
  return v > 0 && std::isfinite(v);
}

// After `key` (lower case) in `low`, a length; false when the key is absent or no length follows.
bool lengthAfter(std::string_view text, const std::string& low, const std::string& key, double& v,
                 bool& inch, bool& bare) {
  const size_t at = low.find(key);
  if (at == std::string::npos) return false;
  size_t i = at + key.size();
  return readLength(text, i, v, inch, bare);
}

}  // namespace

bool parseStockComment(std::string_view comment, StockComment& out) {
  const std::string low = lower(comment);
  size_t i = 0;
  skipSpaces(comment, i);
  if (low.compare(i, 10, "stock box:") == 0) {
    const BlankSpec b = BlankSpec::parse(std::string(comment.substr(i + 6)));
    out.box = b.box;
    return true;
  }
  bool any = false;
  double v = 0;
  bool inch = false, bare = false;
  if (lengthAfter(comment, low, "material thickness:", v, inch, bare)) {
    out.thickness = v;
    out.thicknessInch = inch;
    out.thicknessBare = bare;
    any = true;
  }
  if (lengthAfter(comment, low, "material length:", v, inch, bare)) {
    out.length = v;
    out.lengthInch = inch;
    out.lengthBare = bare;
    any = true;
  }
  if (lengthAfter(comment, low, "width:", v, inch, bare) &&
      low.find("material") != std::string::npos) {
    out.width = v;
    out.widthInch = inch;
    out.widthBare = bare;
    any = true;
  }
  return any;
}

std::optional<Aabb> stockBox(const StockComment& s, double programToMm) {
  if (s.box) return s.box;
  if (!s.length || !s.width || !s.thickness) return std::nullopt;
  auto mm = [&](double v, bool inch, bool bare) {
    return v * (inch ? kMmPerInch : bare ? programToMm : 1.0);
  };
  Aabb b;
  b.min = Vec3d(0, 0, -mm(*s.thickness, s.thicknessInch, s.thicknessBare));
  b.max =
      Vec3d(mm(*s.length, s.lengthInch, s.lengthBare), mm(*s.width, s.widthInch, s.widthBare), 0);
  return b;
}

}  // namespace voxcam::gcode
