#include "core/tool_library.h"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/errors.h"
#include "core/units.h"

namespace voxcam {

namespace {

// "T3", appended piecewise: GCC 12 misfires -Wrestrict on "T" + std::to_string(n) (PR 105329).
std::string tLabel(int n) {
  std::string s = "T";
  s += std::to_string(n);
  return s;
}

using json = nlohmann::json;

struct Ctx {
  std::string path;
  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw InputError(where + ": " + what, path);
  }
};

double num(const Ctx& cx, const json& o, const std::string& key, const std::string& where,
           bool required, double fallback = 0) {
  const auto it = o.find(key);
  if (it == o.end()) {
    if (required) cx.fail(where, "key '" + key + "' is missing");
    return fallback;
  }
  if (!it->is_number()) cx.fail(where + "." + key, "expected a number");
  const double v = it->get<double>();
  if (!std::isfinite(v)) cx.fail(where + "." + key, "not finite");
  return v;
}

// One Fusion entry (data[i]) -> (number, cutter).
std::pair<int, Cutter> fusionTool(const Ctx& cx, const json& e, const std::string& where) {
  if (!e.is_object()) cx.fail(where, "expected an object");
  int number = -1;
  if (const auto pp = e.find("post-process"); pp != e.end()) {
    if (!pp->is_object()) cx.fail(where + ".post-process", "expected an object");
    const double n = num(cx, *pp, "number", where + ".post-process", true);
    if (n < 0 || n != std::floor(n)) cx.fail(where + ".post-process.number", "not a tool number");
    number = int(n);
  } else {
    cx.fail(where, "key 'post-process' (with the tool number) is missing");
  }
  const std::string name = tLabel(number);
  const auto g = e.find("geometry");
  if (g == e.end() || !g->is_object())
    throw InputError(name + " (" + where + "): the entry has no 'geometry'", cx.path);
  const std::string gw = where + ".geometry";
  double scale = 1;
  if (const auto u = e.find("unit"); u != e.end()) {
    if (!u->is_string()) cx.fail(where + ".unit", "expected a string");
    const std::string us = u->get<std::string>();
    if (us == "inches" || us == "inch")
      scale = 25.4;
    else if (us != "millimeters" && us != "mm")
      cx.fail(where + ".unit", "unknown unit '" + us + "' (millimeters, inches)");
  }
  std::string type = "flat end mill";
  if (const auto t = e.find("type"); t != e.end()) {
    if (!t->is_string()) cx.fail(where + ".type", "expected a string");
    type = t->get<std::string>();
  }
  try {
    const double D = num(cx, *g, "DC", gw, true) * scale;
    Cutter c;
    if (type == "flat end mill" || type == "face mill" || type == "slot mill")
      c = Cutter::flat(D);
    else if (type == "ball end mill")
      c = Cutter::ball(D);
    else if (type == "bull nose end mill")
      c = Cutter::bull(D, num(cx, *g, "RE", gw, true) * scale);
    else if (type == "drill")
      c = Cutter::drill(D, num(cx, *g, "SIG", gw, false, 118));
    else if (type == "spot drill" || type == "center drill")
      c = Cutter::vee(D, num(cx, *g, "SIG", gw, false, 90));
    else if (type == "chamfer mill")
      c = Cutter::vee(D, 2 * num(cx, *g, "TA", gw, false, 45));
    else
      throw InputError("tool type '" + type +
                       "' is not supported (flat, ball, bull nose end mill, drill, spot drill, "
                       "chamfer mill)");
    if (g->contains("LCF")) c.setFluteLength(num(cx, *g, "LCF", gw, true) * scale);
    const double shankR =
        g->contains("SFDM") ? num(cx, *g, "SFDM", gw, true) * scale / 2 : c.shankRadius();
    const bool hasLB = g->contains("LB");
    if (hasLB || g->contains("SFDM")) {
      const double lb = hasLB ? num(cx, *g, "LB", gw, true) * scale : c.length();
      if (hasLB && lb < c.fluteLength())
        throw InputError("geometry.LB = " + formatNumber(lb) +
                         " (the stick-out) is shorter than the flutes (" +
                         formatNumber(c.fluteLength()) + " mm)");
      c.setShank(shankR, lb);
    }
    ToolAssembly as;
    as.stickoutGiven = hasLB;
    if (g->contains("NOF")) as.flutes = int(num(cx, *g, "NOF", gw, true));
    if (const auto h = e.find("holder"); h != e.end()) {
      if (!h->is_object()) cx.fail(where + ".holder", "expected an object");
      if (const auto sg = h->find("segments"); sg != h->end()) {
        if (!sg->is_array()) cx.fail(where + ".holder.segments", "expected an array");
        for (size_t i = 0; i < sg->size(); ++i) {
          const std::string sw = where + ".holder.segments[" + std::to_string(i) + "]";
          const json& s = (*sg)[i];
          if (!s.is_object()) cx.fail(sw, "expected an object");
          RevolvedSegment seg;
          seg.h = num(cx, s, "height", sw, true) * scale;
          seg.d = num(cx, s, "lower-diameter", sw, true) * scale;
          seg.dTop = num(cx, s, "upper-diameter", sw, false, seg.d / scale) * scale;
          as.holder.push_back(seg);
        }
      }
    }
    c.setAssembly(as);
    return {number, c};
  } catch (const InputError& ex) {
    if (!ex.where().empty()) throw;
    throw InputError(name + " (" + where + "): " + ex.what(), cx.path);
  }
}

std::pair<int, Cutter> camoticsTool(const Ctx& cx, const std::string& key, const json& e) {
  const std::string where = key;
  size_t used = 0;
  int number = -1;
  try {
    number = std::stoi(key, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != key.size() || number < 0) cx.fail(where, "expected a tool number as the key");
  if (!e.is_object()) cx.fail(where, "expected an object");
  const std::string name = tLabel(number);
  double scale = 1;
  if (const auto u = e.find("units"); u != e.end()) {
    if (!u->is_string()) cx.fail(where + ".units", "expected a string");
    const std::string us = u->get<std::string>();
    if (us == "inch" || us == "imperial")
      scale = 25.4;
    else if (us != "mm" && us != "metric")
      cx.fail(where + ".units", "unknown units '" + us + "' (mm, inch)");
  }
  std::string shape = "cylindrical";
  if (const auto s = e.find("shape"); s != e.end()) {
    if (!s->is_string()) cx.fail(where + ".shape", "expected a string");
    shape = s->get<std::string>();
  }
  try {
    const double D = num(cx, e, "diameter", where, true) * scale;
    Cutter c;
    if (shape == "cylindrical")
      c = Cutter::flat(D);
    else if (shape == "ballnose")
      c = Cutter::ball(D);
    else if (shape == "snubnose")
      c = Cutter::bull(D, (D - num(cx, e, "snub_diameter", where, true) * scale) / 2);
    else if (shape == "conical")
      c = Cutter::vee(D, num(cx, e, "angle", where, false, 90));
    else
      throw InputError("shape '" + shape +
                       "' is not supported (cylindrical, ballnose, snubnose, "
                       "conical)");
    if (e.contains("length")) {
      const double L = num(cx, e, "length", where, true) * scale;
      c.setFluteLength(std::max(L, c.profileHeight()));
      c.setShank(c.shankRadius(), std::max(L, c.fluteLength()));
    }
    return {number, c};
  } catch (const InputError& ex) {
    if (!ex.where().empty()) throw;
    throw InputError(name + " (" + where + "): " + ex.what(), cx.path);
  }
}

}  // namespace

std::map<int, Cutter> parseToolLibrary(const std::string& text, const std::string& path) {
  const Ctx cx{path};
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    std::string msg = e.what();
    if (const size_t close = msg.find("] ");
        msg.starts_with("[json.") && close != std::string::npos)
      msg = msg.substr(close + 2);
    throw InputError("tool library: bad JSON: " + msg, path);
  }
  if (!j.is_object()) cx.fail("$", "a tool library must be a JSON object");
  std::map<int, Cutter> out;
  auto put = [&](std::pair<int, Cutter> t, const std::string& where) {
    if (!out.emplace(t.first, t.second).second)
      cx.fail(where, "tool number " + std::to_string(t.first) + " appears twice");
  };
  if (j.contains("data")) {
    const json& d = j["data"];
    if (!d.is_array()) cx.fail("data", "expected an array of tools");
    for (size_t i = 0; i < d.size(); ++i) {
      const std::string where = "data[" + std::to_string(i) + "]";
      // Fusion libraries also hold holders alone and probes: only cutting tools count.
      if (d[i].is_object() && d[i].contains("type") && d[i]["type"].is_string()) {
        const std::string t = d[i]["type"].get<std::string>();
        if (t == "holder" || t == "probe") continue;
      }
      put(fusionTool(cx, d[i], where), where);
    }
  } else {
    for (const auto& [key, value] : j.items()) put(camoticsTool(cx, key, value), key);
  }
  if (out.empty()) throw InputError("tool library: no tools in it", path);
  return out;
}

std::map<int, Cutter> loadToolLibrary(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError("cannot read the tool library", path);
  std::ostringstream ss;
  ss << f.rdbuf();
  return parseToolLibrary(ss.str(), path);
}

}  // namespace voxcam
