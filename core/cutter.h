#pragma once
// The generalized cutter of Tarbutton et al. 2013, eq. 4.7/4.8: a bottom cone (radius R1, angle β1
// from the horizontal), a torus (tube radius R2) and an upper cone (angle β2 from the vertical,
// height L). In the tool frame (tip at the origin, axis +z) a profile point is
//     r = a1·R1 + R2·(sin φ − sin β1) + a2·L·tan β2
//     z = a1·R1·tan β1 + R2·(cos β1 − cos φ) + a2·L,     a1, a2 ∈ [0,1], φ ∈ [β1, π/2 − β2].
// The bottom cone is a1 ∈ [0,1] with φ = β1, a2 = 0; the torus φ ∈ [β1, π/2 − β2] with a1 = 1,
// a2 = 0; the upper cone a2 ∈ [0,1] with a1 = 1, φ = π/2 − β2 (the three pieces meet tangentially).
// Presets: flat, ball, bull (torus), vee, taper, drill. Above the cutting profile the flutes
// continue straight up to the flute length; above that the shank (shankRadius) continues up to
// the tool's total length. Defaults: fluteLength = max(profileHeight, 4·D), shankRadius =
// radius(), length = fluteLength + 2·D (the length follows setFluteLength until setShank fixes it).
#include <string>
#include <vector>

#include "core/hd.h"
#include "core/math.h"

namespace voxcam {

struct CutterParams {
  double R1 = 0;        // mm
  double R2 = 0;        // mm
  double beta1 = 0;     // rad, bottom cone angle from the horizontal (0 = flat bottom)
  double beta2 = 0;     // rad, upper cone angle from the vertical (0 = straight flank)
  double L = 0;         // mm, height of the upper cone (0 = none)
};

enum class CutterKind { Flat, Ball, Bull, Vee, Taper, Drill, Generalized };

// One revolved segment of a holder or spindle nose, from its lower face upward (mm): a cylinder
// (dTop == d) or a cone frustum.
struct RevolvedSegment {
  double h = 0;     // height
  double d = 0;     // lower diameter
  double dTop = 0;  // upper diameter
};

// What sits above the cutting flutes (issue 20), in the tool frame (tip at 0, axis +z): an
// optional neck (diameter neckDiameter from the flute top up to neckLength above the tip), the
// shank (Cutter::shankRadius) up to the stick-out (Cutter::length(): tip to holder nose), the
// holder segments stacked from the nose upward and the spindle nose segments above the holder.
struct ToolAssembly {
  double neckDiameter = 0;  // 0: no neck
  double neckLength = 0;    // reach: from the tip to the neck's top (mm)
  std::vector<RevolvedSegment> holder;
  std::vector<RevolvedSegment> spindle;
  std::string holderName;  // the preset's name ("ER32"), "" for explicit segments or none
  bool stickoutGiven = false;
  int flutes = 0;                // informational (0: unknown)
  double holderHeight() const;   // sum of the holder segments' heights
  double spindleHeight() const;  // sum of the spindle segments' heights
};

// Holder presets (mm, typical catalogue dimensions, see cutter.cpp): "ER16", "ER25", "ER32"
// (collet chucks: nut + body + flange), "shrink-fit" (a 4.5° shrink chuck for 6 mm shanks) and
// "side-lock" (a Weldon holder). Throws InputError naming the known presets.
std::vector<RevolvedSegment> holderPreset(const std::string& name);

class Cutter {
 public:
  // Presets (mm, degrees). Throw InputError for impossible tools (D ≤ 0, r > D/2, angle ∉ (0,180)…).
  // flat: R1 = D/2. ball: R2 = D/2. bull: R1 = D/2 − r, R2 = r. vee/drill: R1 = D/2,
  // β1 = 90° − angle/2 (height D/2·cot(angle/2)). taper: a tapered flat end mill, flat bottom of
  // diameter tipDiameter (R1 = tip/2), then a cone of the given INCLUDED angle (β2 = angle/2 from
  // the axis) up to diameter D (L = (D − tip)/2 / tan β2); 0 ≤ tip < D.
  static Cutter flat(double diameter);
  static Cutter ball(double diameter);
  static Cutter bull(double diameter, double cornerRadius);
  static Cutter vee(double diameter, double includedAngleDeg);
  static Cutter taper(double diameter, double tipDiameter, double includedAngleDeg);
  static Cutter drill(double diameter, double pointAngleDeg = 118.0);
  // Throws InputError unless R1, R2, L ≥ 0, β1, β2 ∈ [0°, 90°), β1 + β2 ≤ 90° when R2 > 0 (so the
  // profile is monotone) and radius() > 0.
  static Cutter generalized(const CutterParams& p);

  // TOOL strings of INTERFACES.md: "ball:6", "flat:10", "bull:10:1", "vee:6:90", "taper:6:1:10",
  // "drill:5[:118]", a JSON object {"R1":..,"R2":..,"beta1_deg":..,"beta2_deg":..,"L":..} (missing
  // keys are 0; "flute_length" is accepted too), each optionally followed by "@flute_length" or
  // ":@flute_length" (e.g. "ball:6:@25"), or the assembly form of INTERFACES.md:
  // {"type": "flat"|"ball"|"bull"|"vee"|"taper"|"drill", "D": 6, "r": 1, "angle": 90, "tip_d": 1,
  //  "flute": 15, "flutes": 3, "stickout": 25, "shank_d": 6, "neck": {"d": 5.5, "length": 20},
  //  "holder": [{"h": 40, "d": 30, "d_top": 30}, ...] | "ER32", "spindle": [segments]}
  // (the assembly keys are accepted with the R1..L form too). Throws InputError
  // "tool '<spec>': <field>: <what is wrong>".
  static Cutter parse(const std::string& spec);

  CutterKind kind() const { return kind_; }
  const CutterParams& params() const { return p_; }
  std::string describe() const;   // "ball D6 flute 25"

  double radius() const;          // largest cutting radius (top of the profile), mm
  double diameter() const { return 2 * radius(); }
  double profileHeight() const;   // z at the top of the profile (where the straight flank starts)
  // Height of the cutting surface above the tip at radius r (mm); +inf for r > radius().
  double heightAt(double r) const;
  // Radius of the cutter at height h above the tip (inverse of heightAt on the profile; radius()
  // above the profile).
  double widthAt(double h) const;

  double fluteLength() const { return fluteLength_; }
  double shankRadius() const { return shankRadius_; }
  double length() const { return length_; }  // total tool length out of the holder
  // Throw InputError for a flute shorter than profileHeight(), a shank radius ≤ 0 or a total
  // length shorter than the flutes.
  void setFluteLength(double l);
  void setShank(double radius, double length);
  bool centreCutting() const { return centreCutting_; }
  void setCentreCutting(bool c) { centreCutting_ = c; }

  // The assembly above the flutes (neck, holder, spindle nose); the stick-out is length().
  const ToolAssembly& assembly() const { return asm_; }
  bool hasHolder() const { return !asm_.holder.empty() || !asm_.spindle.empty(); }
  // Validates against the flutes and the stick-out and sets it; throws InputError naming the
  // field (neck.d, neck.length, holder[i].h, ...).
  void setAssembly(const ToolAssembly& a);
  double stickout() const { return length_; }

  // Signed distance (mm, < 0 inside the tool body) from point p to the tool whose tip is at `tip`
  // with unit axis `axis` (pointing from the tip into the holder). The body is the revolved
  // profile, the flutes up to fluteLength and the shank above up to length().
  double signedDistance(const Vec3d& p, const Vec3d& tip, const Vec3d& axis = Vec3d::UnitZ()) const;
  // The same in the tool frame: r = radial distance from the axis, z = height above the tip.
  double signedDistanceLocal(double r, double z) const;

 private:
  // Validates p_ and fills the cached breakpoints below; throws InputError.
  void init();

  CutterKind kind_ = CutterKind::Generalized;
  CutterParams p_;
  // Profile breakpoints in the tool frame (mm), cached from p_: end of the bottom cone (r1_, z1_),
  // end of the torus (r2_, z2_), end of the upper cone (r3_ = radius, z3_ = profileHeight), and
  // the torus centre (cr_, cz_).
  double tanB1_ = 0, tanB2_ = 0, sinB1_ = 0, cosB1_ = 1, sinB2_ = 0, cosB2_ = 1;
  double r1_ = 0, z1_ = 0, r2_ = 0, z2_ = 0, r3_ = 0, z3_ = 0, cr_ = 0, cz_ = 0;
  bool lengthSet_ = false;
  double fluteLength_ = 0;
  double shankRadius_ = 0;
  double length_ = 0;
  bool centreCutting_ = true;
  ToolAssembly asm_;
};

}  // namespace voxcam
