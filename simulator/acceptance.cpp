#include "simulator/acceptance.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/errors.h"
#include "core/file_io.h"

namespace voxcam::simulator {

namespace {

const char* kKeys =
    "max_gouge_mm, max_scallop_mm, max_residual_mm, ignore_uncut, max_collisions, "
    "min_holder_clearance_mm";

double number(const nlohmann::json& v, const std::string& key, const std::string& where) {
  if (!v.is_number())
    throw InputError("expected a number (mm) for '" + key + "', got " + std::string(v.type_name()),
                     where + ": " + key);
  const double x = v.get<double>();
  if (!(x >= 0) || !std::isfinite(x))
    throw InputError("'" + key + "' must be a finite number >= 0", where + ": " + key);
  return x;
}

std::string fmt(double x) {
  char b[64];
  std::snprintf(b, sizeof b, "%.6g", x);
  return b;
}

}  // namespace

AcceptanceSpec parseSpec(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object())
    throw InputError(
        "expected a JSON object {" + std::string(kKeys) + "}, got " + std::string(j.type_name()),
        where);
  AcceptanceSpec s;
  for (const auto& [key, v] : j.items()) {
    if (key == "max_gouge_mm") {
      s.maxGougeMm = number(v, key, where);
    } else if (key == "max_scallop_mm") {
      s.maxScallopMm = number(v, key, where);
    } else if (key == "max_residual_mm") {
      s.maxResidualMm = number(v, key, where);
    } else if (key == "ignore_uncut") {
      if (!v.is_boolean())
        throw InputError(
            "expected true or false for 'ignore_uncut', got " + std::string(v.type_name()),
            where + ": " + key);
      s.ignoreUncut = v.get<bool>();
    } else if (key == "max_collisions") {
      if (!v.is_number_integer() &&
          !(v.is_number() && v.get<double>() == std::floor(v.get<double>())))
        throw InputError(
            "expected a whole number for 'max_collisions', got " + std::string(v.type_name()),
            where + ": " + key);
      s.maxCollisions = number(v, key, where);
    } else if (key == "min_holder_clearance_mm") {
      s.minHolderClearanceMm = number(v, key, where);
    } else {
      throw InputError("unknown key '" + key + "' (expected one of " + kKeys + ")",
                       where + ": " + key);
    }
  }
  return s;
}

AcceptanceSpec loadSpec(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw InputError("cannot read the spec", path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(f);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(std::string("bad JSON: ") + e.what(), path);
  }
  return parseSpec(j, path);
}

std::vector<Check> runChecks(const AcceptanceSpec& spec, const CheckInputs& in) {
  std::vector<Check> out;
  auto add = [&](const char* name, double limit, double value, const std::string& what) {
    Check c;
    c.name = name;
    c.limit = limit;
    c.value = value;
    c.pass = value <= limit;
    if (!c.pass)
      c.message = what + " " + fmt(value) + " mm exceeds the limit " + fmt(limit) + " mm";
    out.push_back(c);
  };
  add("max_gouge", spec.maxGougeMm, in.gougeMax, "gouge depth");
  add("max_scallop", spec.maxScallopMm, in.scallopMax, "scallop height");
  add("max_residual", spec.maxResidualMm,
      spec.ignoreUncut ? in.residualMaxFinished : in.residualMax, "residual stock");
  if (!spec.ignoreUncut) {
    Check c;
    c.name = "uncut";
    c.limit = spec.maxScallopMm;
    c.value = in.uncutMax;
    c.pass = !(in.uncutArea > 0) || in.uncutMax <= spec.maxScallopMm;
    if (!c.pass)
      c.message = "uncut material " + fmt(in.uncutMax) + " mm over " + fmt(in.uncutArea) +
                  " mm2 the tool did not reach (ignore_uncut: true to accept)";
    out.push_back(c);
  }
  for (Check& c : collisionChecks(spec, in)) out.push_back(std::move(c));
  return out;
}

std::vector<Check> collisionChecks(const AcceptanceSpec& spec, const CheckInputs& in) {
  std::vector<Check> out;
  size_t total = 0;
  for (const auto& [cls, n] : in.collisions) total += n;
  for (const auto& [cls, n] : in.collisions) {
    Check c;
    c.name = "collisions." + cls;
    c.limit = spec.maxCollisions;
    c.value = double(n);
    c.unit = "";
    c.pass = n == 0 || double(total) <= spec.maxCollisions;
    if (!c.pass)
      c.message = std::to_string(n) + " " + cls + " collision" + (n == 1 ? "" : "s") + " (" +
                  std::to_string(total) + " in all, max_collisions " + fmt(spec.maxCollisions) +
                  ")";
    out.push_back(c);
  }
  if (spec.minHolderClearanceMm) {
    Check c;
    c.name = "min_holder_clearance";
    c.limit = *spec.minHolderClearanceMm;
    c.value = in.holderClearance ? *in.holderClearance : 1e30;
    c.pass = !in.holderClearance || *in.holderClearance >= *spec.minHolderClearanceMm;
    if (!in.holderClearance) c.value = -1;  // nothing came within the horizon: passes
    if (!c.pass)
      c.message =
          "holder clearance " + fmt(c.value) + " mm is below the minimum " + fmt(c.limit) + " mm";
    out.push_back(c);
  }
  return out;
}

bool verdict(const std::vector<Check>& checks) {
  for (const Check& c : checks)
    if (!c.pass) return false;
  return true;
}

nlohmann::json checksJson(const std::vector<Check>& checks) {
  nlohmann::json a = nlohmann::json::array();
  for (const Check& c : checks) {
    nlohmann::json o = {{"name", c.name}, {"limit", c.limit}, {"value", c.value}, {"pass", c.pass}};
    if (!c.pass) o["message"] = c.message;
    a.push_back(o);
  }
  return a;
}

nlohmann::json specJson(const AcceptanceSpec& s) {
  return {
      {"max_gouge_mm", s.maxGougeMm},
      {"max_scallop_mm", s.maxScallopMm},
      {"max_residual_mm", s.maxResidualMm},
      {"ignore_uncut", s.ignoreUncut},
      {"max_collisions", s.maxCollisions},
      {"min_holder_clearance_mm",
       s.minHolderClearanceMm ? nlohmann::json(*s.minHolderClearanceMm) : nlohmann::json(nullptr)}};
}

std::string junitXml(const std::vector<Check>& checks, double seconds, const std::string& suite) {
  size_t failures = 0;
  for (const Check& c : checks) failures += c.pass ? 0 : 1;
  std::ostringstream o;
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  o << "<testsuites name=\"voxcam\" tests=\"" << checks.size() << "\" failures=\"" << failures
    << "\" errors=\"0\" time=\"" << fmt(seconds) << "\">\n";
  o << "  <testsuite name=\"" << xmlEscape(suite) << "\" tests=\"" << checks.size()
    << "\" failures=\"" << failures << "\" errors=\"0\" skipped=\"0\" time=\"" << fmt(seconds)
    << "\">\n";
  for (const Check& c : checks) {
    o << "    <testcase name=\"" << xmlEscape(c.name) << "\" classname=\"" << xmlEscape(suite)
      << "\" time=\"0\">\n";
    const std::string u = c.unit.empty() ? "" : " " + c.unit;
    o << "      <system-out>value " << fmt(c.value) << u << ", limit " << fmt(c.limit) << u
      << "</system-out>\n";
    if (!c.pass)
      o << "      <failure message=\"" << xmlEscape(c.message) << "\" type=\"" << xmlEscape(c.name)
        << "\">" << xmlEscape(c.message) << "</failure>\n";
    o << "    </testcase>\n";
  }
  o << "  </testsuite>\n</testsuites>\n";
  return o.str();
}

void writeJunit(const std::string& path, const std::vector<Check>& checks, double seconds) {
  const std::string xml = junitXml(checks, seconds);
  writeFileAtomic(path, xml.data(), xml.size(), "JUnit file");
}

std::string xmlEscape(const std::string& s) {
  std::string o;
  for (const char c : s) {
    switch (c) {
      case '&':
        o += "&amp;";
        break;
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '"':
        o += "&quot;";
        break;
      case '\'':
        o += "&#39;";  // the numeric form: valid in XML and in HTML
        break;
      default:
        o += c;
    }
  }
  return o;
}

}  // namespace voxcam::simulator
