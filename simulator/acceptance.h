#pragma once
// Acceptance: SPEC.json (INTERFACES.md) -> checks -> verdict, and the JUnit report of the checks.
//   {"max_gouge_mm": 0.005, "max_scallop_mm": 0.02, "max_residual_mm": 0.35, "ignore_uncut": false}
// Missing keys take the defaults below; an unknown key or a wrong type is an InputError naming the
// key path (e.g. "SPEC.json: max_gouge_mm") and what was expected.
// Checks, in this order: max_gouge (gouge.max_depth_mm <= max_gouge_mm), max_scallop
// (scallop.max_mm), max_residual (residual.max_mm; without the uncut samples when ignore_uncut),
// uncut (unless ignore_uncut: uncut.max_mm must not exceed max_scallop_mm, i.e. no uncut area),
// then one check per collision class (issue 20, collision.h) "collisions.holder" ...
// "collisions.travel": its count, failing when the total exceeds max_collisions (default 0) and
// the class has any, and "min_holder_clearance" (the smallest holder clearance over the tools)
// when min_holder_clearance_mm is set.
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace voxcam::simulator {

struct AcceptanceSpec {
  double maxGougeMm = 0.005;
  double maxScallopMm = 0.02;
  double maxResidualMm = 0.35;
  bool ignoreUncut = false;
  double maxCollisions = 0;                    // count
  std::optional<double> minHolderClearanceMm;  // mm
};

// `where` names the source in messages ("SPEC.json path" or "scene.spec"). Throws InputError.
AcceptanceSpec parseSpec(const nlohmann::json& j, const std::string& where);
AcceptanceSpec loadSpec(const std::string& path);  // throws InputError (missing, bad JSON, keys)

struct Check {
  std::string name;
  double limit = 0;
  double value = 0;
  bool pass = true;
  std::string message;  // why it failed ("" on pass)
  std::string unit = "mm";  // of value and limit ("" for counts)
};

// Values used by the checks (mm).
struct CheckInputs {
  double gougeMax = 0;
  double scallopMax = 0;
  double residualMax = 0;          // over the whole part
  double residualMaxFinished = 0;  // over samples not uncut
  double uncutMax = 0;
  double uncutArea = 0;
  std::map<std::string, size_t> collisions;  // per class (every class of collision.h listed)
  std::optional<double> holderClearance;     // smallest over the tools, mm (none: no holder seen)
};

// The collision checks alone (also part of runChecks): what `voxcam simulate` could apply.
std::vector<Check> collisionChecks(const AcceptanceSpec& spec, const CheckInputs& in);

std::vector<Check> runChecks(const AcceptanceSpec& spec, const CheckInputs& in);
bool verdict(const std::vector<Check>& checks);               // all pass
nlohmann::json checksJson(const std::vector<Check>& checks);  // [{"name","limit","value","pass"}]
nlohmann::json specJson(const AcceptanceSpec& spec);

// JUnit XML: one <testsuite name="voxcam.verify"> with one <testcase> per check, a <failure> for
// each failed one. Written through a temporary name, renamed on success.
std::string junitXml(const std::vector<Check>& checks, double seconds,
                     const std::string& suite = "voxcam.verify");
void writeJunit(const std::string& path, const std::vector<Check>& checks, double seconds);

// Text for XML or HTML attribute and element content: & < > " ' as entities. Used by junit.xml
// here and by render/'s report.html.
std::string xmlEscape(const std::string& s);

}  // namespace voxcam::simulator
