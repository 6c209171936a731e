#include "gcode/tool_header.h"

#include <cctype>
#include <charconv>
#include <cstdio>
#include <string>

namespace voxcam::gcode {
namespace {

std::string upper(std::string_view s) {
  std::string u(s);
  for (char& c : u) c = char(std::toupper(static_cast<unsigned char>(c)));
  return u;
}

// Reads a number at s[i…] (sign, digits, dot); returns false if none.
bool readNumber(const std::string& s, size_t& i, double& v) {
  while (i < s.size() && s[i] == ' ') ++i;
  size_t j = i;
  if (j < s.size() && (s[j] == '-' || s[j] == '+')) ++j;
  size_t digitsStart = j;
  while (j < s.size() && (std::isdigit(static_cast<unsigned char>(s[j])) || s[j] == '.')) ++j;
  if (j == digitsStart) return false;
  std::string num = s.substr(i, j - i);
  if (num[0] == '+') num.erase(0, 1);
  if (num.back() == '.') num.pop_back();
  if (num.empty() || num == "-") return false;
  auto r = std::from_chars(num.data(), num.data() + num.size(), v, std::chars_format::fixed);
  if (r.ec != std::errc()) return false;
  i = j;
  return true;
}

// Value after "KEY=" or "KEY =" or "KEY:" (KEY preceded by a non-letter).
bool keyValue(const std::string& s, const char* key, double& v) {
  const size_t kl = std::char_traits<char>::length(key);
  for (size_t p = s.find(key); p != std::string::npos; p = s.find(key, p + 1)) {
    if (p > 0 && std::isalpha(static_cast<unsigned char>(s[p - 1]))) continue;
    size_t i = p + kl;
    while (i < s.size() && s[i] == ' ') ++i;
    if (i < s.size() && (s[i] == '=' || s[i] == ':')) ++i;
    else continue;
    if (readNumber(s, i, v)) return true;
  }
  return false;
}

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace

bool parseToolComment(std::string_view comment, ToolDef& out) {
  const std::string s = upper(comment);
  size_t i = 0;
  while (i < s.size() && s[i] == ' ') ++i;
  if (i + 1 >= s.size() || s[i] != 'T' || !std::isdigit(static_cast<unsigned char>(s[i + 1])))
    return false;
  ++i;
  // A tool number beyond any tool table (fuzz_gcode: "(T1888…8)" overflowed int) is not a tool
  // header: the comment is left alone.
  constexpr int kMaxTool = 999999;
  int number = 0;
  while (i < s.size() && std::isdigit(static_cast<unsigned char>(s[i]))) {
    number = number * 10 + (s[i++] - '0');
    if (number > kMaxTool) return false;
  }
  // "T1 M6" or "T1 : …" — the rest must describe a tool.
  ToolDef t;
  t.number = number;
  t.description = std::string(comment);
  double d = 0;
  bool haveD = keyValue(s, "D", d) || keyValue(s, "DIAMETER", d) || keyValue(s, "DIA", d);
  if (!haveD) {
    // CamBam "( T0 : 1.0 )": a bare number after a colon.
    size_t j = i;
    while (j < s.size() && s[j] == ' ') ++j;
    if (j < s.size() && s[j] == ':') {
      ++j;
      haveD = readNumber(s, j, d);
    }
  }
  if (!haveD || d <= 0) return false;
  t.diameter = d;
  double v = 0;
  if (keyValue(s, "CR", v)) t.cornerRadius = v;
  if (keyValue(s, "TAPER", v)) t.taperAngleDeg = v;
  if (keyValue(s, "FLUTE", v) || keyValue(s, "LOC", v)) t.fluteLength = v;
  const bool ball = s.find("BALL") != std::string::npos;
  const bool drill = s.find("DRILL") != std::string::npos;
  if (ball && t.cornerRadius == 0) t.cornerRadius = d / 2;
  if (drill && t.taperAngleDeg == 0) t.taperAngleDeg = 118;
  if (t.cornerRadius > d / 2) t.cornerRadius = d / 2;
  out = t;
  return true;
}

void scaleTool(ToolDef& t, double k) {
  t.diameter *= k;
  t.cornerRadius *= k;
  t.fluteLength *= k;
  t.lengthOffset *= k;
}

std::string ToolDef::spec() const {
  std::string s;
  const double r = diameter / 2;
  if (taperAngleDeg > 0 && taperAngleDeg < 180) {
    s = "vee:" + fmt(diameter) + ":" + fmt(taperAngleDeg);
  } else if (cornerRadius > 0 && std::abs(cornerRadius - r) <= 1e-9 * std::max(1.0, r)) {
    s = "ball:" + fmt(diameter);
  } else if (cornerRadius > 0) {
    s = "bull:" + fmt(diameter) + ":" + fmt(cornerRadius);
  } else {
    s = "flat:" + fmt(diameter);
  }
  if (fluteLength > 0) s += ":@" + fmt(fluteLength);
  return s;
}

}  // namespace voxcam::gcode
