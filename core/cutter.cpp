#include "core/cutter.h"

#include <cctype>
#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>
#include <string_view>
#include <vector>

#include "core/errors.h"
#include "core/units.h"

namespace voxcam {

namespace {

constexpr double kHalfPi = kPi / 2;

std::string fmt(double v) { return formatNumber(v); }

void requireDiameter(double d) {
  if (!std::isfinite(d)) throw InputError("diameter " + fmt(d) + " is not finite");
  if (!(d > 0)) throw InputError("diameter " + fmt(d) + " must be > 0");
}

void requireAngle(double deg, const char* what) {
  if (!std::isfinite(deg) || !(deg > 0) || !(deg < 180))
    throw InputError(std::string(what) + " " + fmt(deg) +
                     "° must lie strictly between 0° and 180°");
}

// Squared distance from p to the segment a–b in the (r, z) half-plane (squared, so the caller
// takes one square root for all segments).
double segmentDistance2(double pr, double pz, double ar, double az, double br, double bz) {
  const double dr = br - ar, dz = bz - az;
  const double len2 = dr * dr + dz * dz;
  double t = 0;
  if (len2 > 0) t = std::clamp(((pr - ar) * dr + (pz - az) * dz) / len2, 0.0, 1.0);
  const double er = pr - (ar + t * dr), ez = pz - (az + t * dz);
  return er * er + ez * ez;
}

std::string_view trim(std::string_view s) {
  const auto ws = " \t\r\n";
  const size_t b = s.find_first_not_of(ws);
  if (b == std::string_view::npos) return {};
  return s.substr(b, s.find_last_not_of(ws) - b + 1);
}

std::vector<std::string_view> splitColons(std::string_view s) {
  std::vector<std::string_view> out;
  size_t start = 0;
  while (true) {
    const size_t c = s.find(':', start);
    if (c == std::string_view::npos) {
      out.push_back(s.substr(start));
      break;
    }
    out.push_back(s.substr(start, c - start));
    start = c + 1;
  }
  return out;
}

double jsonNumber(const nlohmann::json& v, const std::string& key) {
  if (!v.is_number()) throw InputError("key '" + key + "' must be a number");
  const double d = v.get<double>();
  if (!std::isfinite(d)) throw InputError("key '" + key + "' is not finite");
  return d;
}

// Holder / spindle segments: [{"h": .., "d": .., "d_top": ..}, ...]; `field` names the key.
std::vector<RevolvedSegment> parseSegments(const nlohmann::json& v, const std::string& field) {
  if (v.is_string()) {
    if (field != "holder")
      throw InputError("key '" + field + "' must be an array of segments {h, d, d_top}");
    return holderPreset(v.get<std::string>());
  }
  if (!v.is_array() || v.empty())
    throw InputError("key '" + field + "' must be a non-empty array of segments {h, d, d_top}" +
                     (field == "holder" ? std::string(" or a preset name") : std::string()));
  std::vector<RevolvedSegment> out;
  for (size_t i = 0; i < v.size(); ++i) {
    const std::string at = field + "[" + std::to_string(i) + "]";
    const nlohmann::json& e = v[i];
    if (!e.is_object()) throw InputError("key '" + at + "' must be an object {h, d, d_top}");
    RevolvedSegment seg;
    bool hasH = false, hasD = false, hasTop = false;
    for (const auto& [key, value] : e.items()) {
      const std::string k = at + "." + key;
      if (key == "h") {
        seg.h = jsonNumber(value, k);
        hasH = true;
      } else if (key == "d") {
        seg.d = jsonNumber(value, k);
        hasD = true;
      } else if (key == "d_top") {
        seg.dTop = jsonNumber(value, k);
        hasTop = true;
      } else {
        throw InputError("unknown key '" + k + "' (h, d, d_top)");
      }
    }
    if (!hasH) throw InputError("key '" + at + ".h' is missing");
    if (!hasD) throw InputError("key '" + at + ".d' is missing");
    if (!hasTop) seg.dTop = seg.d;
    out.push_back(seg);
  }
  return out;
}

Cutter parseJson(std::string_view text, std::optional<double>& flute) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    std::string msg = e.what();
    // Drop nlohmann's "[json.exception.parse_error.101] " tag: it means nothing to a user.
    if (const size_t close = msg.find("] ");
        msg.starts_with("[json.") && close != std::string::npos)
      msg = msg.substr(close + 2);
    throw InputError("bad JSON: " + msg);
  }
  if (!j.is_object()) throw InputError("a JSON tool must be an object");
  CutterParams p;
  std::optional<std::string> type;
  std::optional<double> D, r, angle, tipD, stickout, shankD;
  ToolAssembly as;
  bool generalizedKeys = false;
  auto number = jsonNumber;
  for (const auto& [key, value] : j.items()) {
    if (key == "R1") {
      p.R1 = number(value, key);
      generalizedKeys = true;
    } else if (key == "R2") {
      p.R2 = number(value, key);
      generalizedKeys = true;
    } else if (key == "beta1_deg") {
      p.beta1 = degToRad(number(value, key));
      generalizedKeys = true;
    } else if (key == "beta2_deg") {
      p.beta2 = degToRad(number(value, key));
      generalizedKeys = true;
    } else if (key == "L") {
      p.L = number(value, key);
      generalizedKeys = true;
    } else if (key == "flute_length" || key == "flute") {
      if (flute) throw InputError("flute length given twice (key '" + key + "' and '@')");
      flute = number(value, key);
    } else if (key == "type") {
      if (!value.is_string()) throw InputError("key 'type' must be a string");
      type = value.get<std::string>();
    } else if (key == "D") {
      D = number(value, key);
    } else if (key == "r") {
      r = number(value, key);
    } else if (key == "angle" || key == "angle_deg") {
      angle = number(value, key);
    } else if (key == "tip_d" || key == "tip_D") {
      tipD = number(value, key);
    } else if (key == "flutes") {
      const double n = number(value, key);
      if (n < 0 || n != std::floor(n) || n > 1000)
        throw InputError("key 'flutes' must be a whole number ≥ 0");
      as.flutes = int(n);
    } else if (key == "stickout") {
      stickout = number(value, key);
    } else if (key == "shank_d") {
      shankD = number(value, key);
    } else if (key == "neck") {
      if (!value.is_object()) throw InputError("key 'neck' must be an object {d, length}");
      bool hasD = false, hasL = false;
      for (const auto& [nk, nv] : value.items()) {
        if (nk == "d") {
          as.neckDiameter = number(nv, "neck.d");
          hasD = true;
        } else if (nk == "length") {
          as.neckLength = number(nv, "neck.length");
          hasL = true;
        } else {
          throw InputError("unknown key 'neck." + nk + "' (d, length)");
        }
      }
      if (!hasD) throw InputError("key 'neck.d' is missing");
      if (!hasL) throw InputError("key 'neck.length' is missing");
      if (!(as.neckDiameter > 0))
        throw InputError("neck.d = " + fmt(as.neckDiameter) + " must be > 0");
    } else if (key == "holder") {
      as.holder = parseSegments(value, "holder");
      if (value.is_string()) as.holderName = value.get<std::string>();
    } else if (key == "spindle") {
      as.spindle = parseSegments(value, "spindle");
    } else {
      throw InputError("unknown key '" + key +
                       "' (type, D, r, angle, tip_d, flute, flutes, stickout, shank_d, neck, "
                       "holder, spindle; or R1, R2, beta1_deg, beta2_deg, L, flute_length)");
    }
  }
  Cutter c;
  if (type) {
    if (generalizedKeys)
      throw InputError(
          "key 'type' and the generalized keys R1, R2, beta1_deg, beta2_deg, L "
          "exclude each other");
    if (!D) throw InputError("key 'D' is missing (the cutting diameter)");
    const std::string& t = *type;
    auto need = [&](const std::optional<double>& v, const char* k) {
      if (!v) throw InputError("type '" + t + "' needs key '" + k + "'");
      return *v;
    };
    if (t == "flat")
      c = Cutter::flat(*D);
    else if (t == "ball")
      c = Cutter::ball(*D);
    else if (t == "bull")
      c = Cutter::bull(*D, need(r, "r"));
    else if (t == "vee")
      c = Cutter::vee(*D, need(angle, "angle"));
    else if (t == "taper")
      c = Cutter::taper(*D, need(tipD, "tip_d"), need(angle, "angle"));
    else if (t == "drill")
      c = angle ? Cutter::drill(*D, *angle) : Cutter::drill(*D);
    else
      throw InputError("key 'type': unknown tool type '" + t +
                       "' (flat, ball, bull, vee, taper, drill)");
  } else {
    if (D || r || angle || tipD) throw InputError("keys D, r, angle, tip_d need key 'type'");
    c = Cutter::generalized(p);
  }
  if (flute) {
    c.setFluteLength(*flute);
    flute.reset();
  }
  if (stickout || shankD) {
    const double len = stickout ? *stickout : c.length();
    if (stickout && *stickout < c.fluteLength())
      throw InputError("stickout = " + fmt(*stickout) + " is shorter than the flutes (" +
                       fmt(c.fluteLength()) + " mm)");
    const double sr = shankD ? *shankD / 2 : c.shankRadius();
    if (shankD && !(*shankD > 0)) throw InputError("shank_d = " + fmt(*shankD) + " must be > 0");
    c.setShank(sr, len);
  }
  as.stickoutGiven = stickout.has_value();
  c.setAssembly(as);
  return c;
}

Cutter parseSpecString(std::string_view body) {
  const auto parts = splitColons(body);
  const std::string name(parts[0]);
  const size_t n = parts.size() - 1;
  auto num = [&](size_t i, const char* what) { return parseNumber(trim(parts[i]), what); };
  auto arity = [&](size_t lo, size_t hi, const char* usage) {
    if (n < lo || n > hi)
      throw InputError(name + " takes " + usage + ", got " + std::to_string(n) +
                       (n == 1 ? " value" : " values"));
  };
  if (name == "ball") {
    arity(1, 1, "a diameter (ball:D)");
    return Cutter::ball(num(1, "diameter"));
  }
  if (name == "flat") {
    arity(1, 1, "a diameter (flat:D)");
    return Cutter::flat(num(1, "diameter"));
  }
  if (name == "bull") {
    arity(2, 2, "a diameter and a corner radius (bull:D:r)");
    return Cutter::bull(num(1, "diameter"), num(2, "corner radius"));
  }
  if (name == "vee") {
    arity(2, 2, "a diameter and an included angle (vee:D:angle_deg)");
    return Cutter::vee(num(1, "diameter"), num(2, "angle"));
  }
  if (name == "taper") {
    arity(3, 3, "a diameter, a tip diameter and an included angle (taper:D:tip_D:angle_deg)");
    return Cutter::taper(num(1, "diameter"), num(2, "tip diameter"), num(3, "angle"));
  }
  if (name == "drill") {
    arity(1, 2, "a diameter and an optional point angle (drill:D[:angle_deg])");
    return n == 2 ? Cutter::drill(num(1, "diameter"), num(2, "point angle"))
                  : Cutter::drill(num(1, "diameter"));
  }
  throw InputError("unknown tool kind '" + name +
                   "' (ball, flat, bull, vee, taper, drill or a JSON object)");
}

}  // namespace

void Cutter::init() {
  const CutterParams& p = p_;
  for (double v : {p.R1, p.R2, p.beta1, p.beta2, p.L})
    if (!std::isfinite(v)) throw InputError("cutter parameters must be finite");
  if (p.R1 < 0) throw InputError("R1 = " + fmt(p.R1) + " must be ≥ 0");
  if (p.R2 < 0) throw InputError("R2 = " + fmt(p.R2) + " must be ≥ 0");
  if (p.L < 0) throw InputError("L = " + fmt(p.L) + " must be ≥ 0");
  if (p.beta1 < 0 || p.beta1 >= kHalfPi)
    throw InputError("beta1 = " + fmt(radToDeg(p.beta1)) + "° must lie in [0°, 90°)");
  if (p.beta2 < 0 || p.beta2 >= kHalfPi)
    throw InputError("beta2 = " + fmt(radToDeg(p.beta2)) + "° must lie in [0°, 90°)");
  // With a torus, φ runs from β1 to 90° − β2: an empty range would fold the profile back.
  if (p.R2 > 0 && p.beta1 + p.beta2 > kHalfPi * (1 + 1e-12))
    throw InputError("beta1 + beta2 = " + fmt(radToDeg(p.beta1 + p.beta2)) +
                     "° exceeds 90°: the profile would not be monotone");
  tanB1_ = std::tan(p.beta1);
  tanB2_ = std::tan(p.beta2);
  sinB1_ = std::sin(p.beta1);
  cosB1_ = std::cos(p.beta1);
  sinB2_ = std::sin(p.beta2);
  cosB2_ = std::cos(p.beta2);
  r1_ = p.R1;
  z1_ = p.R1 * tanB1_;
  cr_ = p.R1 - p.R2 * sinB1_;
  cz_ = z1_ + p.R2 * cosB1_;
  r2_ = p.R1 + p.R2 * (cosB2_ - sinB1_);
  z2_ = z1_ + p.R2 * (cosB1_ - sinB2_);
  r3_ = r2_ + p.L * tanB2_;
  z3_ = z2_ + p.L;
  if (!(r3_ > 0)) throw InputError("the cutter has no radius (R1, R2 and L·tan beta2 all zero)");
  if (!std::isfinite(r3_) || !std::isfinite(z3_))
    throw InputError("the cutter profile is not finite");
  const double d = 2 * r3_;
  fluteLength_ = std::max(z3_, 4 * d);
  shankRadius_ = r3_;
  length_ = fluteLength_ + 2 * d;
  lengthSet_ = false;
}

Cutter Cutter::generalized(const CutterParams& p) {
  Cutter c;
  c.kind_ = CutterKind::Generalized;
  c.p_ = p;
  c.init();
  return c;
}

Cutter Cutter::flat(double diameter) {
  requireDiameter(diameter);
  Cutter c = generalized({.R1 = diameter / 2});
  c.kind_ = CutterKind::Flat;
  return c;
}

Cutter Cutter::ball(double diameter) {
  requireDiameter(diameter);
  Cutter c = generalized({.R2 = diameter / 2});
  c.kind_ = CutterKind::Ball;
  return c;
}

Cutter Cutter::bull(double diameter, double cornerRadius) {
  requireDiameter(diameter);
  if (!std::isfinite(cornerRadius) || cornerRadius < 0)
    throw InputError("corner radius " + fmt(cornerRadius) + " must be ≥ 0");
  if (cornerRadius > diameter / 2)
    throw InputError("corner radius " + fmt(cornerRadius) + " exceeds D/2 = " + fmt(diameter / 2));
  Cutter c = generalized({.R1 = diameter / 2 - cornerRadius, .R2 = cornerRadius});
  c.kind_ = CutterKind::Bull;
  return c;
}

Cutter Cutter::vee(double diameter, double includedAngleDeg) {
  requireDiameter(diameter);
  requireAngle(includedAngleDeg, "included angle");
  Cutter c = generalized({.R1 = diameter / 2, .beta1 = degToRad(90.0 - includedAngleDeg / 2)});
  c.kind_ = CutterKind::Vee;
  return c;
}

Cutter Cutter::drill(double diameter, double pointAngleDeg) {
  requireDiameter(diameter);
  requireAngle(pointAngleDeg, "point angle");
  Cutter c = generalized({.R1 = diameter / 2, .beta1 = degToRad(90.0 - pointAngleDeg / 2)});
  c.kind_ = CutterKind::Drill;
  return c;
}

Cutter Cutter::taper(double diameter, double tipDiameter, double includedAngleDeg) {
  requireDiameter(diameter);
  if (!std::isfinite(tipDiameter) || tipDiameter < 0)
    throw InputError("tip diameter " + fmt(tipDiameter) + " must be ≥ 0");
  if (tipDiameter >= diameter)
    throw InputError("tip diameter " + fmt(tipDiameter) + " must be below the diameter " +
                     fmt(diameter));
  requireAngle(includedAngleDeg, "included angle");
  const double beta2 = degToRad(includedAngleDeg / 2);
  Cutter c = generalized(
      {.R1 = tipDiameter / 2, .beta2 = beta2, .L = (diameter - tipDiameter) / 2 / std::tan(beta2)});
  c.kind_ = CutterKind::Taper;
  return c;
}

Cutter Cutter::parse(const std::string& spec) {
  const std::string_view s = trim(spec);
  const std::string prefix = "tool '" + std::string(s) + "': ";
  if (s.empty())
    throw InputError(prefix +
                     "empty tool spec (ball:D, flat:D, bull:D:r, vee:D:angle, "
                     "taper:D:tip:angle, drill:D[:angle] or a JSON object)");
  try {
    std::string_view body = s;
    std::optional<double> flute;
    if (const size_t at = s.rfind('@'); at != std::string_view::npos) {
      flute = parseNumber(trim(s.substr(at + 1)), "flute length");
      body = trim(s.substr(0, at));
      if (body.ends_with(':')) body = trim(body.substr(0, body.size() - 1));
    }
    Cutter c = body.starts_with('{') || body.starts_with('[') ? parseJson(body, flute)
                                                              : parseSpecString(body);
    if (flute) c.setFluteLength(*flute);
    return c;
  } catch (const InputError& e) {
    throw InputError(prefix + e.what());
  }
}

std::string Cutter::describe() const {
  std::string s;
  const std::string d = fmt(diameter());
  switch (kind_) {
    case CutterKind::Flat:
      s = "flat D" + d;
      break;
    case CutterKind::Ball:
      s = "ball D" + d;
      break;
    case CutterKind::Bull:
      s = "bull D" + d + " r" + fmt(p_.R2);
      break;
    case CutterKind::Vee:
      s = "vee D" + d + " angle " + fmt(180 - 2 * radToDeg(p_.beta1));
      break;
    case CutterKind::Drill:
      s = "drill D" + d + " angle " + fmt(180 - 2 * radToDeg(p_.beta1));
      break;
    case CutterKind::Taper:
      s = "taper D" + d + " tip " + fmt(2 * p_.R1) + " angle " + fmt(2 * radToDeg(p_.beta2));
      break;
    case CutterKind::Generalized:
      s = "generalized R1 " + fmt(p_.R1) + " R2 " + fmt(p_.R2) + " beta1 " +
          fmt(radToDeg(p_.beta1)) + " beta2 " + fmt(radToDeg(p_.beta2)) + " L " + fmt(p_.L);
      break;
  }
  s += " flute " + fmt(fluteLength_);
  if (shankRadius_ != r3_) s += " shank D" + fmt(2 * shankRadius_);
  if (asm_.neckDiameter > 0)
    s += " neck D" + fmt(asm_.neckDiameter) + " to " + fmt(asm_.neckLength);
  if (!asm_.holder.empty()) {
    s += " holder " + (asm_.holderName.empty() ? std::to_string(asm_.holder.size()) + " segments"
                                               : asm_.holderName);
    s += " stickout " + fmt(length_);
  }
  return s;
}

double Cutter::radius() const { return r3_; }

double Cutter::profileHeight() const { return z3_; }

double Cutter::heightAt(double r) const {
  r = std::abs(r);
  if (r > r3_) return kInf;
  if (r <= r1_) return r * tanB1_;
  if (r <= r2_) {
    // Torus (z-clearance step 3, "solve for φ"): sin φ from r, then z from cos φ.
    const double s = std::min((r - p_.R1) / p_.R2 + sinB1_, 1.0);
    const double c = std::sqrt(std::max((1 - s) * (1 + s), 0.0));
    return z1_ + p_.R2 * (cosB1_ - c);
  }
  // Upper cone ("solve for a2"); r > r2_ implies tan β2 > 0 here.
  return std::min(z2_ + (r - r2_) / tanB2_, z3_);
}

double Cutter::widthAt(double h) const {
  if (!(h >= 0)) return 0;
  if (h <= z1_) return tanB1_ > 0 ? std::min(h / tanB1_, r1_) : r1_;
  if (h <= z2_) {
    const double c = std::clamp(cosB1_ - (h - z1_) / p_.R2, 0.0, 1.0);
    const double s = std::sqrt((1 - c) * (1 + c));
    return std::min(p_.R1 + p_.R2 * (s - sinB1_), r2_);
  }
  if (h <= z3_) return std::min(r2_ + (h - z2_) * tanB2_, r3_);
  return r3_;
}

void Cutter::setFluteLength(double l) {
  if (!std::isfinite(l)) throw InputError("flute length " + fmt(l) + " is not finite");
  if (l < z3_ * (1 - 1e-12))
    throw InputError("flute length " + fmt(l) + " is shorter than the cutting profile (" +
                     fmt(z3_) + " mm high)");
  const double flute = std::max(l, z3_);
  if (lengthSet_ && length_ < flute)
    throw InputError("flute length " + fmt(l) + " exceeds the tool length " + fmt(length_));
  fluteLength_ = flute;
  if (!lengthSet_) length_ = fluteLength_ + 2 * diameter();
}

double ToolAssembly::holderHeight() const {
  double h = 0;
  for (const RevolvedSegment& s : holder) h += s.h;
  return h;
}

double ToolAssembly::spindleHeight() const {
  double h = 0;
  for (const RevolvedSegment& s : spindle) h += s.h;
  return h;
}

// Typical catalogue dimensions (mm), from the nose upward, each ending in a 40-taper flange
// (BT40 / SK40: flange Ø63, about 16 mm thick, JIS B 6339 / DIN 69871):
//   ER collet chucks: the clamping nut of ISO 15488 / DIN 6499 (Rego-Fix ER nut catalogue: ER16
//   Ø32 × 17.5, ER25 Ø42 × 20, ER32 Ø50 × 22.5), then the chuck body up to the flange;
//   shrink-fit: DIN 69882-8 shrink chuck for a 6 mm shank, nose Ø21, 4.5° half-angle over 80 mm;
//   side-lock: a DIN 1835-B (Weldon) end mill holder for 12 mm shanks, body Ø42 × 50.
std::vector<RevolvedSegment> holderPreset(const std::string& name) {
  std::string n;
  for (char ch : name) n += char(std::tolower(static_cast<unsigned char>(ch)));
  const RevolvedSegment flange{16, 63, 63};
  if (n == "er16") return {{17.5, 32, 32}, {30, 32, 40}, flange};
  if (n == "er25") return {{20, 42, 42}, {30, 42, 50}, flange};
  if (n == "er32") return {{22.5, 50, 50}, {30, 50, 56}, flange};
  if (n == "shrink-fit" || n == "shrinkfit" || n == "shrink")
    return {{80, 21, 21 + 2 * 80 * std::tan(degToRad(4.5))}, flange};
  if (n == "side-lock" || n == "sidelock" || n == "weldon") return {{50, 42, 42}, flange};
  throw InputError("holder: unknown preset '" + name +
                   "' (ER16, ER25, ER32, shrink-fit, side-lock or segments [{h, d, d_top}])");
}

void Cutter::setAssembly(const ToolAssembly& a) {
  if (a.neckDiameter != 0 || a.neckLength != 0) {
    if (!std::isfinite(a.neckDiameter) || !(a.neckDiameter > 0))
      throw InputError("neck.d = " + fmt(a.neckDiameter) + " must be > 0");
    if (!std::isfinite(a.neckLength) || a.neckLength < fluteLength_)
      throw InputError("neck.length = " + fmt(a.neckLength) +
                       " must reach at least the flute length (" + fmt(fluteLength_) +
                       " mm; it is measured from the tip)");
    if (a.neckLength > length_)
      throw InputError("neck.length = " + fmt(a.neckLength) + " exceeds the stickout (" +
                       fmt(length_) + " mm)");
  }
  auto check = [](const std::vector<RevolvedSegment>& segs, const char* field) {
    for (size_t i = 0; i < segs.size(); ++i) {
      const std::string at = std::string(field) + "[" + std::to_string(i) + "]";
      const RevolvedSegment& s = segs[i];
      if (!std::isfinite(s.h) || !(s.h > 0))
        throw InputError(at + ".h = " + fmt(s.h) + " must be > 0");
      if (!std::isfinite(s.d) || !(s.d > 0))
        throw InputError(at + ".d = " + fmt(s.d) + " must be > 0");
      if (!std::isfinite(s.dTop) || !(s.dTop > 0))
        throw InputError(at + ".d_top = " + fmt(s.dTop) + " must be > 0");
    }
  };
  check(a.holder, "holder");
  check(a.spindle, "spindle");
  if (!a.spindle.empty() && a.holder.empty())
    throw InputError("spindle: a spindle nose needs a holder below it");
  asm_ = a;
}

void Cutter::setShank(double radius, double length) {
  if (!std::isfinite(radius) || !(radius > 0))
    throw InputError("shank radius " + fmt(radius) + " must be > 0");
  if (!std::isfinite(length) || length < fluteLength_)
    throw InputError("tool length " + fmt(length) + " is shorter than the flutes (" +
                     fmt(fluteLength_) + " mm)");
  shankRadius_ = radius;
  length_ = length;
  lengthSet_ = true;
}

double Cutter::signedDistanceLocal(double r, double z) const {
  r = std::abs(r);
  const double F = fluteLength_, S = shankRadius_, H = length_;
  // Distance to the meridian outline, axis excluded (it is interior): bottom cone, torus arc,
  // upper cone, flank, step to the shank, shank, top. The nearest point of a solid of revolution
  // lies in the query's own meridian half-plane, so this 2D distance is the exact 3D one.
  double d2 = segmentDistance2(r, z, 0, 0, r1_, z1_);
  d2 = std::min(d2, segmentDistance2(r, z, r2_, z2_, r3_, z3_));
  d2 = std::min(d2, segmentDistance2(r, z, r3_, z3_, r3_, F));
  d2 = std::min(d2, segmentDistance2(r, z, r3_, F, S, F));
  d2 = std::min(d2, segmentDistance2(r, z, S, F, S, H));
  d2 = std::min(d2, segmentDistance2(r, z, S, H, 0, H));
  double d = std::sqrt(d2);
  if (p_.R2 > 0) {
    // The arc point at φ is centre + R2·(sin φ, −cos φ); q lies in the arc's wedge
    // [β1, 90° − β2] (at most 90° wide) when it is counter-clockwise of the start direction
    // and clockwise of the end direction, which avoids an atan2.
    const double qr = r - cr_, qz = z - cz_;
    const double ccwOfStart = sinB1_ * qz + cosB1_ * qr;  // cross((sin β1, −cos β1), q)
    const double cwOfEnd = qr * -sinB2_ - qz * cosB2_;    // cross(q, (cos β2, −sin β2))
    if (ccwOfStart >= 0 && cwOfEnd >= 0)
      d = std::min(d, std::abs(std::sqrt(qr * qr + qz * qz) - p_.R2));
  }
  const bool inside = z >= 0 && z <= H && r <= (z <= F ? widthAt(z) : S);
  return inside ? -d : d;
}

double Cutter::signedDistance(const Vec3d& p, const Vec3d& tip, const Vec3d& axis) const {
  const Vec3d v = p - tip;
  const double z = v.dot(axis);
  // The rejection's norm, not sqrt(|v|² − z²), which loses all digits near the axis.
  return signedDistanceLocal((v - z * axis).norm(), z);
}

}  // namespace voxcam
