#include "gcode/machine_profile.h"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/errors.h"
#include "gcode/arc.h"

namespace voxcam::gcode {
namespace {

using nlohmann::json;

[[noreturn]] void bad(const std::string& where, const std::string& key, const std::string& why) {
  throw InputError("machine profile: " + key + ": " + why, where);
}

double positive(const json& j, const std::string& where, const std::string& key, bool zeroOk) {
  if (!j.is_number()) bad(where, key, "expected a number");
  const double v = j.get<double>();
  if (!std::isfinite(v) || v < 0 || (!zeroOk && v == 0))
    bad(where, key, zeroOk ? "must be >= 0" : "must be > 0");
  return v;
}

constexpr const char* kAxisNames[6] = {"x", "y", "z", "a", "b", "c"};

// x..c -> 0..5; -1 for anything else.
int axisOf(const std::string& name) {
  for (int q = 0; q < 6; ++q)
    if (name == kAxisNames[q]) return q;
  return -1;
}

}  // namespace

MachineProfile parseMachineProfile(const std::string& text, const std::string& where) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    throw InputError(std::string("machine profile is not valid JSON: ") + e.what(), where);
  }
  if (!j.is_object()) throw InputError("machine profile: expected a JSON object", where);
  MachineProfile p;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& k = it.key();
    const json& v = it.value();
    if (k == "name") {
      if (!v.is_string()) bad(where, k, "expected a string");
      p.name = v.get<std::string>();
    } else if (k == "rapid_mm_min") {
      p.limits.rapidRate = positive(v, where, k, false);
    } else if (k == "axis_rapid") {
      if (!v.is_object()) bad(where, k, "expected an object of axis: rate");
      for (auto a = v.begin(); a != v.end(); ++a) {
        const int axis = axisOf(a.key());
        if (axis < 0) bad(where, k + "." + a.key(), "unknown axis (x, y, z, a, b, c)");
        const double r = positive(a.value(), where, k + "." + a.key(), false);
        if (axis < 3) p.limits.axisRapid[axis] = r;
        else p.limits.rotaryRapidDegPerMin = std::min(p.limits.rotaryRapidDegPerMin, r);
      }
    } else if (k == "max_feed_mm_min") {
      p.limits.maxFeed = positive(v, where, k, true);
    } else if (k == "accel_mm_s2") {
      p.limits.accel = positive(v, where, k, true);
    } else if (k == "junction_deviation_mm") {
      p.limits.junctionDeviation = positive(v, where, k, true);
    } else if (k == "tool_change_s") {
      p.limits.toolChangeSeconds = positive(v, where, k, true);
    } else if (k == "rapid") {
      if (v != "straight" && v != "dogleg") bad(where, k, "expected \"straight\" or \"dogleg\"");
      p.rapidDogleg = v == "dogleg";
      p.limits.rapidDogleg = p.rapidDogleg;
    } else if (k == "travel") {
      if (!v.is_object()) bad(where, k, "expected an object of axis: [min, max]");
      for (auto a = v.begin(); a != v.end(); ++a) {
        const int axis = axisOf(a.key());
        const std::string key = k + "." + a.key();
        if (axis < 0) bad(where, key, "unknown axis (x, y, z, a, b, c)");
        const json& r = a.value();
        if (!r.is_array() || r.size() != 2 || !r[0].is_number() || !r[1].is_number())
          bad(where, key, "expected [min, max]");
        const double lo = r[0].get<double>(), hi = r[1].get<double>();
        if (!std::isfinite(lo) || !std::isfinite(hi) || !(lo < hi))
          bad(where, key, "min must be below max");
        p.travel[size_t(axis)] = std::make_pair(lo, hi);
      }
    } else if (k == "work_offset") {
      if (!v.is_array() || v.size() != 3) bad(where, k, "expected [x, y, z]");
      for (int q = 0; q < 3; ++q) {
        if (!v[size_t(q)].is_number()) bad(where, k, "expected [x, y, z]");
        p.workOffset[q] = v[size_t(q)].get<double>();
      }
    } else {
      bad(where, k, "unknown key");
    }
  }
  return p;
}

MachineProfile readMachineProfile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError("cannot open machine profile", path);
  std::stringstream s;
  s << f.rdbuf();
  return parseMachineProfile(s.str(), path);
}

std::vector<TravelEvent> checkTravel(const MoveList& moves, const MachineProfile& profile,
                                     size_t maxEvents, size_t* total) {
  std::vector<TravelEvent> out;
  size_t n = 0;
  bool any = false;
  for (const auto& t : profile.travel) any |= t.has_value();
  if (!any) {
    if (total) *total = 0;
    return out;
  }
  for (const Move& m : moves) {
    // The path's extent per axis, machine frame: ends, and an arc's bulge (sampled finely:
    // within 1e-4 of its radius).
    double lo[6], hi[6];
    Vec3d atLo[6], atHi[6];
    const auto take = [&](const Vec4d& p, const Vec2d& bc, bool init) {
      const double v[6] = {p[0] + profile.workOffset[0], p[1] + profile.workOffset[1],
                           p[2] + profile.workOffset[2], p[3], bc[0], bc[1]};
      for (int k = 0; k < 6; ++k) {
        if (init || v[k] < lo[k]) lo[k] = v[k], atLo[k] = p.head<3>();
        if (init || v[k] > hi[k]) hi[k] = v[k], atHi[k] = p.head<3>();
      }
    };
    take(m.to, m.toBC, true);
    if (!m.fromUnknown) take(m.from, m.fromBC, false);
    if (m.kind == MoveKind::Arc) {
      const int segs = std::max(16, std::min(4096, arcSegmentCount(m, 1e-4)));
      for (int s = 1; s < segs; ++s) take(arcPointAt(m, double(s) / segs), m.toBC, false);
    }
    for (int k = 0; k < 6; ++k) {
      const auto& t = profile.travel[size_t(k)];
      if (!t) continue;
      const bool under = lo[k] < t->first - 1e-9, over = hi[k] > t->second + 1e-9;
      if (!under && !over) continue;
      ++n;
      if (out.size() >= maxEvents) continue;
      TravelEvent e;
      e.line = m.line;
      e.tool = m.tool;
      e.axis = "XYZABC"[k];
      e.value = over ? hi[k] : lo[k];
      e.limit = over ? t->second : t->first;
      e.at = over ? atHi[k] : atLo[k];
      out.push_back(e);
    }
  }
  if (total) *total = n;
  return out;
}

}  // namespace voxcam::gcode
