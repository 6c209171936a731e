#include "simulator/engagement.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include "core/errors.h"
#include "core/file_io.h"
#include "gcode/arc.h"

namespace voxcam::simulator {

namespace {

constexpr double kPi = 3.14159265358979323846;

std::string toolKey(int n) {
  std::string s = "T";
  s += std::to_string(n);
  return s;
}

// Presets. kc1.1 and mc: typical values of the Kienzle law (O. Kienzle, "Die Bestimmung von
// Kräften und Leistungen an spanenden Werkzeugen und Werkzeugmaschinen", VDI-Z 94 (1952)) as
// tabulated per ISO 513 material group in Sandvik Coromant's "Technical guide — Machining
// formulas and definitions" / material classification (MC codes): N1.2.Z.AG wrought aluminium,
// aged (6061-T6); P1.2.Z.AN unalloyed steel C 0.25–0.55 %, annealed (1045, ~180 HB); P2.5.Z.HT
// low-alloy steel, hardened and tempered (P20 mould steel, ~300 HB). The chip loads are common
// starting values for carbide end mills of 6–12 mm; override with a file or --chip-load.
const std::map<std::string, Material>& presets() {
  static const std::map<std::string, Material> m = {
      {"aluminium-6061", {"aluminium 6061-T6", 700, 0.25, 0.08, 0}},
      {"steel-1045", {"steel 1045", 1600, 0.25, 0.05, 0}},
      {"p20", {"P20 mould steel", 2000, 0.25, 0.04, 0}},
  };
  return m;
}

double moveLength(const gcode::Move& m) {
  if (m.kind == gcode::MoveKind::Arc) return gcode::arcLength(m);
  return (m.to.head<3>() - m.from.head<3>()).norm();
}

}  // namespace

std::vector<std::string> materialPresetNames() {
  std::vector<std::string> n;
  for (const auto& [k, v] : presets()) n.push_back(k);
  return n;
}

Material loadMaterial(const std::string& spec) {
  std::string key = spec;
  std::transform(key.begin(), key.end(), key.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  for (const char* alias : {"aluminum-6061", "al6061", "6061"})
    if (key == alias) key = "aluminium-6061";
  if (key == "1045") key = "steel-1045";
  const auto it = presets().find(key);
  if (it != presets().end()) return it->second;
  std::ifstream f(spec, std::ios::binary);
  if (!f) {
    std::string names;
    for (const std::string& n : materialPresetNames()) names += (names.empty() ? "" : ", ") + n;
    throw InputError("unknown material '" + spec + "' (a JSON file or one of: " + names + ")",
                     "--material");
  }
  std::stringstream ss;
  ss << f.rdbuf();
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(ss.str());
  } catch (const nlohmann::json::exception& e) {
    throw InputError(std::string("material file is not JSON: ") + e.what(), spec);
  }
  if (!j.is_object()) throw InputError("material file must hold a JSON object", spec);
  Material m;
  m.name = j.value("name", spec);
  auto num = [&](const char* k, double def, bool required) {
    if (!j.contains(k)) {
      if (required) throw InputError(std::string("material needs \"") + k + "\"", spec);
      return def;
    }
    if (!j[k].is_number()) throw InputError(std::string("\"") + k + "\" must be a number", spec);
    return j[k].get<double>();
  };
  m.kc11 = num("kc1_1", 0, true);
  m.mc = num("mc", 0.25, false);
  m.chipLoadMm = num("chip_load_mm", 0, false);
  m.maxPowerKw = num("max_power_kw", 0, false);
  if (!(m.kc11 > 0)) throw InputError("\"kc1_1\" must be > 0 (N/mm²)", spec);
  if (!(m.mc >= 0 && m.mc < 1)) throw InputError("\"mc\" must be in [0, 1)", spec);
  if (!(m.chipLoadMm >= 0)) throw InputError("\"chip_load_mm\" must be >= 0", spec);
  if (!(m.maxPowerKw >= 0)) throw InputError("\"max_power_kw\" must be >= 0", spec);
  return m;
}

int flutesFor(const Cutter& c, const EngagementParams& p) {
  return p.flutes > 0 ? p.flutes : c.assembly().flutes;
}

MoveEngagement narrowEngagement(const MoveEngagement& e, double ae) {
  MoveEngagement g = e;
  if (!(ae < e.aeMm) || e.radiusMm <= 0) return g;
  const double R = e.radiusMm;
  ae = std::max(ae, 0.0);
  if (R - e.sHi <= e.sLo + R)
    g.sLo = e.sHi - ae;  // the side at the +R edge holds the material
  else
    g.sHi = e.sLo + ae;
  g.aeMm = ae;
  g.theta1 = std::acos(std::clamp(g.sHi / R, -1.0, 1.0));
  g.theta2 = std::acos(std::clamp(g.sLo / R, -1.0, 1.0));
  g.angleRad = std::max(0.0, g.theta2 - g.theta1);
  return g;
}

double MoveEngagement::hexFactor() const {
  double k;
  if (theta1 <= 0.5 * kPi && theta2 >= 0.5 * kPi)
    k = 1;
  else
    k = std::max(std::sin(theta1), std::sin(theta2));
  if (descent > 0) k = std::max(std::cos(descent) * k, std::sin(descent));
  return k;
}

MoveEngagement atFeed(const MoveEngagement& g, const gcode::Move& m, double feed, int flutes,
                      double rpm, const std::optional<Material>& mat) {
  MoveEngagement e = g;
  const double s = std::abs(rpm);
  e.fzMm = flutes > 0 && s > 0 ? feed / (flutes * s) : 0;
  e.mrrMm3Min = e.lengthMm > 0 ? e.volumeMm3 / e.lengthMm * feed : 0;
  e.hexMm = e.hmMm = e.powerKw = 0;
  if (e.cuts && e.fzMm > 0) {
    e.hexMm = e.fzMm * e.hexFactor();
    const double phi = e.theta2 - e.theta1;
    // (a point contact, φ = 0: its one chip)
    e.hmMm = phi > 1e-9 ? e.fzMm * (std::cos(e.theta1) - std::cos(e.theta2)) / phi : e.hexMm;
    if (e.descent > 0)
      e.hmMm = std::max(e.hmMm * std::cos(e.descent), e.fzMm * std::sin(e.descent));
  }
  if (mat && e.cuts) {
    // kc grows without bound as hm -> 0; the law is fitted from about 0.01 mm up.
    const double hm = std::max(e.hmMm, 0.01);
    const double kc = mat->kc11 * std::pow(hm, -mat->mc);
    e.powerKw = kc * e.mrrMm3Min / 60e6;
  }
  (void)m;
  return e;
}

std::vector<MoveEngagement> computeEngagement(const Simulation& sim, const EngagementParams& p) {
  const auto& rec = sim.engagementRecord();
  const gcode::MoveList& moves = sim.moves();
  std::vector<MoveEngagement> out(moves.size());
  if (rec.binStart.size() != moves.size() + 1) return out;
  const double v = sim.voxel();
  const double v3 = v * v * v, q = v / 8;
  for (size_t i = 0; i < moves.size(); ++i) {
    const gcode::Move& m = moves[i];
    MoveEngagement& e = out[i];
    e.lengthMm = moveLength(m);
    unsigned long long mass = 0;
    int hlo = std::numeric_limits<int>::max(), hhi = std::numeric_limits<int>::min();
    for (uint32_t b = rec.binStart[i]; b < rec.binStart[i + 1]; ++b) {
      mass += rec.mass[b];
      hlo = std::min(hlo, rec.hlo[b]);
      hhi = std::max(hhi, rec.hhi[b]);
    }
    e.volumeMm3 = double(mass) / 65536.0 * v3;
    const bool crossed = hhi >= hlo;
    e.cuts = m.kind != gcode::MoveKind::Rapid &&
             (crossed || (e.lengthMm > 0 && e.volumeMm3 / e.lengthMm >= v * v));
    if (m.fromUnknown) e.cuts = false;
    const Vec3d d = m.to.head<3>() - m.from.head<3>();
    const double lh = d.head<2>().norm();
    if (d.z() < 0 && m.kind != gcode::MoveKind::Arc) e.descent = std::atan2(-d.z(), lh);
    if (!crossed) continue;
    const Cutter& c = sim.cutterFor(m.tool);
    const double top = std::max(0.0, hhi * q + q);
    e.apMm = std::max(0.0, (hhi - hlo) * q + v);
    e.radiusMm = c.widthAt(std::min(top, c.fluteLength()));
    if (!(e.radiusMm > 0)) e.radiusMm = c.radius();
    const double R = e.radiusMm;
    if (lh <= 1e-9 && m.kind != gcode::MoveKind::Arc) {
      // A plunge: the whole circle cuts.
      e.sLo = -R;
      e.sHi = R;
      e.descent = d.z() < 0 ? 0.5 * kPi : 0;
    } else {
      e.sLo = std::clamp(rec.slo[i] * q - 0.5 * v + 0.5 * q, -R, R);
      e.sHi = std::clamp(rec.shi[i] * q + 0.5 * v + 0.5 * q, -R, R);
      // Within a voxel of the tool's edge is the edge: the angle's acos is steep there.
      if (e.sLo < -R + v) e.sLo = -R;
      if (e.sHi > R - v) e.sHi = R;
    }
    e.aeMm = std::max(0.0, e.sHi - e.sLo);
    e.theta1 = std::acos(std::clamp(e.sHi / R, -1.0, 1.0));
    e.theta2 = std::acos(std::clamp(e.sLo / R, -1.0, 1.0));
    e.angleRad = std::max(0.0, e.theta2 - e.theta1);
    // The span holds material only where the cross-section says so: a level move's ae is at
    // most its largest removed cross-section over ap (windows of 5 bins, so a move half in air
    // keeps the ae of its cutting half), e.g. the two slivers at a slot's exit are not a slot.
    if (e.descent == 0 && e.apMm > 0) {
      const uint32_t b0 = rec.binStart[i], nb = rec.binStart[i + 1] - b0;
      double best = 0;
      if (nb >= 5) {
        const double binLen = lh / nb;
        for (uint32_t b = 0; b + 5 <= nb; ++b) {
          unsigned long long ms = 0;
          int lo5 = std::numeric_limits<int>::max(), hi5 = std::numeric_limits<int>::min();
          for (uint32_t k = b; k < b + 5; ++k) {
            ms += rec.mass[b0 + k];
            lo5 = std::min(lo5, rec.hlo[b0 + k]);
            hi5 = std::max(hi5, rec.hhi[b0 + k]);
          }
          if (hi5 < lo5) continue;
          const double a = double(ms) / 65536.0 * v3 / (5 * binLen);
          best = std::max(best, a / ((hi5 - lo5) * q + v));
        }
      } else if (e.lengthMm > 0) {
        best = e.volumeMm3 / e.lengthMm / e.apMm;
      }
      if (best < e.aeMm) e = narrowEngagement(e, best);
    }
  }
  for (size_t i = 0; i < moves.size(); ++i) {
    const gcode::Move& m = moves[i];
    if (m.fromUnknown) continue;
    int fl = 0;
    try {
      fl = flutesFor(sim.cutterFor(m.tool), p);
    } catch (const InputError&) {
      continue;
    }
    const double rpm = p.spindleRpm > 0 ? p.spindleRpm : m.spindle;
    out[i] = atFeed(out[i], m, m.feed, fl, rpm, p.material);
  }
  return out;
}

MoveProfile moveProfile(const Simulation& sim, size_t i) {
  const auto& rec = sim.engagementRecord();
  MoveProfile p;
  if (rec.binStart.size() != sim.moves().size() + 1 || i >= sim.moves().size()) return p;
  const gcode::Move& m = sim.moves()[i];
  const double v = sim.voxel(), v3 = v * v * v, q = v / 8;
  const uint32_t b0 = rec.binStart[i], nb = rec.binStart[i + 1] - b0;
  const double len = m.kind == gcode::MoveKind::Arc
                         ? gcode::arcLength(m)
                         : (nb > 1 ? (m.to.head<2>() - m.from.head<2>()).norm()
                                   : (m.to.head<3>() - m.from.head<3>()).norm());
  p.binLengthMm = len / nb;
  p.area.resize(nb);
  p.ap.resize(nb);
  for (uint32_t b = 0; b < nb; ++b) {
    p.area[b] = p.binLengthMm > 0 ? double(rec.mass[b0 + b]) / 65536.0 * v3 / p.binLengthMm : 0;
    p.ap[b] = rec.hhi[b0 + b] >= rec.hlo[b0 + b] ? (rec.hhi[b0 + b] - rec.hlo[b0 + b]) * q + v : 0;
  }
  return p;
}

nlohmann::json engagementJson(const gcode::Move& m, const MoveEngagement& e, bool withPower) {
  const char* kind = m.kind == gcode::MoveKind::Rapid ? "rapid"
                     : m.kind == gcode::MoveKind::Arc ? "arc"
                                                      : "feed";
  nlohmann::json j = {{"line", m.line},
                      {"tool", m.tool},
                      {"kind", kind},
                      {"feed", m.feed},
                      {"cuts", e.cuts},
                      {"length_mm", e.lengthMm},
                      {"volume_mm3", e.volumeMm3},
                      {"mrr_mm3_min", e.mrrMm3Min},
                      {"ae_mm", e.aeMm},
                      {"ap_mm", e.apMm},
                      {"angle_deg", e.angleRad * 180 / kPi},
                      {"fz_mm", e.fzMm},
                      {"hex_mm", e.hexMm},
                      {"hm_mm", e.hmMm}};
  if (withPower) j["power_kw"] = e.powerKw;
  return j;
}

nlohmann::json engagementSummary(const gcode::MoveList& moves, const std::vector<MoveEngagement>& e,
                                 bool withPower) {
  struct Acc {
    size_t cutting = 0, air = 0;
    double volume = 0, cutLen = 0;
    double aeMax = 0, apMax = 0, angleMax = 0, hexMax = 0, mrrMax = 0, powerMax = 0;
    double aeSum = 0, hexSum = 0;
    int hexLine = 0;
  };
  std::map<int, Acc> per;
  for (size_t i = 0; i < moves.size() && i < e.size(); ++i) {
    const gcode::Move& m = moves[i];
    if (m.kind == gcode::MoveKind::Rapid || m.fromUnknown) continue;
    Acc& a = per[m.tool];
    if (!e[i].cuts) {
      ++a.air;
      continue;
    }
    ++a.cutting;
    a.volume += e[i].volumeMm3;
    a.cutLen += e[i].lengthMm;
    a.aeSum += e[i].aeMm * e[i].lengthMm;
    a.hexSum += e[i].hexMm * e[i].lengthMm;
    a.aeMax = std::max(a.aeMax, e[i].aeMm);
    a.apMax = std::max(a.apMax, e[i].apMm);
    a.angleMax = std::max(a.angleMax, e[i].angleRad);
    if (e[i].hexMm > a.hexMax) {
      a.hexMax = e[i].hexMm;
      a.hexLine = m.line;
    }
    a.mrrMax = std::max(a.mrrMax, e[i].mrrMm3Min);
    a.powerMax = std::max(a.powerMax, e[i].powerKw);
  }
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [t, a] : per) {
    nlohmann::json k = {{"cutting_moves", a.cutting},
                        {"air_moves", a.air},
                        {"removed_volume_mm3", a.volume},
                        {"cutting_length_mm", a.cutLen},
                        {"ae_max_mm", a.aeMax},
                        {"ae_mean_mm", a.cutLen > 0 ? a.aeSum / a.cutLen : 0.0},
                        {"ap_max_mm", a.apMax},
                        {"angle_max_deg", a.angleMax * 180 / kPi},
                        {"hex_max_mm", a.hexMax},
                        {"hex_max_line", a.hexLine},
                        {"hex_mean_mm", a.cutLen > 0 ? a.hexSum / a.cutLen : 0.0},
                        {"mrr_max_mm3_min", a.mrrMax}};
    if (withPower) k["power_max_kw"] = a.powerMax;
    j[toolKey(t)] = k;
  }
  return j;
}

void writeEngagementLines(const std::string& path, const gcode::MoveList& moves,
                          const std::vector<MoveEngagement>& e, bool withPower) {
  writeFileAtomic(
      path,
      [&](std::ostream& f) {
        for (size_t i = 0; i < moves.size() && i < e.size(); ++i)
          f << engagementJson(moves[i], e[i], withPower).dump() << "\n";
      },
      "engagement file");
}

}  // namespace voxcam::simulator
