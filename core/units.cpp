#include "core/units.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <system_error>

#include "core/errors.h"

namespace voxcam {

double parseNumber(std::string_view text, const std::string& what) {
  // Appended piecewise: GCC 12 misfires -Wrestrict on `"'" + std::string&&` (PR 105329).
  std::string quoted = "'";
  quoted += text;
  quoted += '\'';
  if (text.empty()) throw InputError(what + " is empty");
  std::string_view body = text;
  // from_chars refuses a leading '+', which people do write ("+4"); "+-4" or "++4" stays an error.
  if (body.front() == '+') {
    body.remove_prefix(1);
    if (body.empty() || body.front() == '+' || body.front() == '-')
      throw InputError(what + " " + quoted + " is not a number");
  }
  double v = 0;
  const char* first = body.data();
  const char* last = body.data() + body.size();
  auto [ptr, ec] = std::from_chars(first, last, v, std::chars_format::general);
  if (ec == std::errc::result_out_of_range)
    throw InputError(what + " " + quoted + " is out of range");
  if (ec != std::errc() || ptr != last) throw InputError(what + " " + quoted + " is not a number");
  if (!std::isfinite(v)) throw InputError(what + " " + quoted + " is not finite");
  return v;
}

std::string formatNumber(double value) {
  if (value == 0) return "0";  // also turns -0 into "0"
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", value);
  return buf;
}

}  // namespace voxcam
