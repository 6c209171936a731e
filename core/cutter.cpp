#include "core/cutter.h"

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
  auto number = [](const nlohmann::json& v, const std::string& key) {
    if (!v.is_number()) throw InputError("key '" + key + "' must be a number");
    const double d = v.get<double>();
    if (!std::isfinite(d)) throw InputError("key '" + key + "' is not finite");
    return d;
  };
  for (const auto& [key, value] : j.items()) {
    if (key == "R1")
      p.R1 = number(value, key);
    else if (key == "R2")
      p.R2 = number(value, key);
    else if (key == "beta1_deg")
      p.beta1 = degToRad(number(value, key));
    else if (key == "beta2_deg")
      p.beta2 = degToRad(number(value, key));
    else if (key == "L")
      p.L = number(value, key);
    else if (key == "flute_length") {
      if (flute) throw InputError("flute length given twice (key 'flute_length' and '@')");
      flute = number(value, key);
    } else {
      throw InputError("unknown key '" + key + "' (R1, R2, beta1_deg, beta2_deg, L, flute_length)");
    }
  }
  return Cutter::generalized(p);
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
