#include "tools/scene/scene.h"

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "core/blank_spec.h"
#include "core/cutter.h"
#include "core/errors.h"
#include "tools/scene/json_reader.h"
#include "tools/scene/scene_parts.h"

namespace fs = std::filesystem;

namespace voxcam::scene {

namespace {

std::string resolve(const std::string& dir, const std::string& p) {
  const fs::path path(p);
  return (path.is_absolute() ? path : fs::path(dir) / path).lexically_normal().string();
}

std::string requireFile(JsonObject& o, const std::string& key, const std::string& dir) {
  const std::string p = resolve(dir, o.string(key));
  if (!fs::is_regular_file(p))
    throw InputError(o.pathOf(key) + ": file not found: " + p, SourceLocation{o.file()});
  return p;
}

PartSource parsePart(JsonObject o, const std::string& dir) {
  PartSource p;
  const int given = int(o.has("mesh")) + int(o.has("generate")) + int(o.has("from_relief"));
  if (given != 1)
    throw InputError(o.path() + ": expected exactly one of \"mesh\", \"generate\", \"from_relief\"",
                     SourceLocation{o.file()});
  if (o.has("mesh")) {
    p.kind = PartSource::MeshFile;
    p.mesh = requireFile(o, "mesh", dir);
  } else if (o.has("generate")) {
    p.kind = PartSource::Generated;
    p.generator = o.string("generate");
    const auto names = generatedPartNames();
    if (std::find(names.begin(), names.end(), p.generator) == names.end()) {
      std::string list;
      for (const auto& n : names) list += (list.empty() ? "" : " | ") + n;
      o.fail("generate", "one of " + list);
    }
  } else {
    if (!o.boolean("from_relief", false)) o.fail("from_relief", "true");
    p.kind = PartSource::FromRelief;
  }
  o.done();
  return p;
}

std::string toolString(const nlohmann::json& v, const std::string& path, const std::string& file) {
  std::string spec;
  if (v.is_string()) {
    spec = v.get<std::string>();
  } else if (v.is_object()) {
    spec = v.dump();
  } else {
    throw InputError(path + ": expected a TOOL string or object, got " + describeJson(v),
                     SourceLocation{file});
  }
  try {
    (void)Cutter::parse(spec);
  } catch (const InputError& e) {
    throw InputError(path + ": " + e.what(), SourceLocation{file});
  }
  return spec;
}

void parseRelief(JsonObject& o, const std::string& dir, relief::ReliefJobOptions& r) {
  r.imagePath = requireFile(o, "image", dir);
  r.width = o.positive("width");
  if (o.has("height")) r.height = o.positive("height");
  r.depth = o.positive("depth");
  r.invert = o.boolean("invert", false);
  r.gamma = o.positive("gamma", 1.0);
  r.stepover = o.positive("stepover", 0);
  if (o.has("scallop")) r.scallop = o.positive("scallop");
  if (o.has("cylinder_radius")) r.cylinderRadius = o.positive("cylinder_radius");
  r.fullWrap = o.boolean("full_wrap", false);
  r.smooth = o.string("smooth", "paper");
  r.wrap = o.oneOf("wrap", {"exact", "paper"}, "exact");
  r.arch = o.string("arch", "");
  r.chordTol = o.positive("chord_tol", r.chordTol);
  r.roughTool = o.string("rough_tool", "");
  r.stepdown = o.nonNegative("stepdown", 0);
  r.allowance = o.nonNegative("allowance", 0);
}

}  // namespace

Scene parseScene(const nlohmann::json& j, const std::string& file, const std::string& dir) {
  JsonObject root(j, "", file);
  Scene s;
  s.path = file;
  s.dir = dir;
  s.name = root.string("name", fs::path(file).stem().string());
  if (s.name.empty() || s.name.find('/') != std::string::npos || s.name == "." || s.name == "..")
    root.fail("name", "a non-empty name without '/'");
  s.description = root.string("description", "");

  // Tools first: operations refer to them.
  if (root.has("tools")) {
    JsonObject t = root.object("tools");
    const auto& tj = root.raw("tools");
    for (auto it = tj.begin(); it != tj.end(); ++it) {
      const std::string& key = it.key();
      const std::string path = t.pathOf(key);
      int number = -1;
      if (key.size() >= 2 && (key[0] == 'T' || key[0] == 't') &&
          key.find_first_not_of("0123456789", 1) == std::string::npos && key.size() <= 6)
        number = std::stoi(key.substr(1));
      if (number < 0)
        throw InputError(path + ": tool keys are T<number> (\"T1\", \"T2\", ...)",
                         SourceLocation{file});
      std::string name = "T";  // piecewise: GCC 12 misfires -Wrestrict on "T" + string (PR 105329)
      name += std::to_string(number);
      s.tools[name] = toolString(t.raw(key), path, file);
    }
    t.done();
  }

  if (root.has("gcode")) {
    s.gcode = requireFile(root, "gcode", dir);
    s.unitsIn = root.oneOf("units_in", {"mm", "inch"}, "mm");
  }

  if (root.has("operations")) {
    const auto& ops = root.raw("operations");
    if (!ops.is_array() || ops.empty()) root.fail("operations", "a non-empty array");
    if (!s.gcode.empty())
      throw InputError("operations: give either \"operations\" (plan) or \"gcode\" (verify a "
                       "program), not both",
                       SourceLocation{file});
    for (size_t i = 0; i < ops.size(); ++i) {
      JsonObject o(ops[i], indexPath("operations", i), file);
      Operation op;
      op.type = o.oneOf("type", {"rough", "finish", "relief"}, "");
      if (op.type.empty()) o.fail("type", "one of rough | finish | relief");
      op.tool = o.string("tool");
      if (!s.tools.count(op.tool)) o.fail("tool", "a key of \"tools\"");
      op.toolNumber = std::stoi(op.tool.substr(1));
      if (op.type == "rough") {
        op.stepdown = o.positive("stepdown");
        op.stepover = o.positive("stepover", 0);
        op.allowance = o.nonNegative("allowance", 0.3);
      } else if (op.type == "finish") {
        op.stepover = o.positive("stepover", 0);
        op.scallop = o.positive("scallop", 0);
        op.angleDeg = o.number("angle", 0);
        op.milling = o.oneOf("milling", {"zigzag", "climb", "conventional"}, "zigzag");
        op.strategy = o.oneOf("strategy", {"raster", "steep_and_shallow"}, "raster");
        op.steepAngleDeg = o.positive("steep_angle", 45);
        if (op.steepAngleDeg >= 90) o.fail("steep_angle", "degrees between 0 and 90");
        op.contourStep = o.positive("contour_step", 0);
      } else {
        parseRelief(o, dir, op.relief);
      }
      o.done();  // a misspelt key first: it explains a "missing" one
      if (op.type == "relief" && op.relief.stepover <= 0 && !op.relief.scallop)
        o.fail("stepover", "a number > 0 (or give \"scallop\")");
      if (op.type == "finish" && (op.stepover > 0) == (op.scallop > 0))
        throw InputError(o.path() + ": give exactly one of \"stepover\" and \"scallop\"",
                         SourceLocation{file});
      s.operations.push_back(std::move(op));
    }
  }
  if (s.gcode.empty() && s.operations.empty())
    throw InputError("the scene needs \"operations\" (plan) or \"gcode\" (verify a program)",
                     SourceLocation{file});

  // Plan order the planner supports: at most one roughing before finishing; relief alone.
  size_t rough = 0, finish = 0, relief = 0;
  for (size_t i = 0; i < s.operations.size(); ++i) {
    const auto& op = s.operations[i];
    if (op.type == "rough") {
      if (rough++ || finish)
        throw InputError(indexPath("operations", i) +
                             ": one roughing operation, before the finishing ones",
                         SourceLocation{file});
    }
    finish += op.type == "finish";
    relief += op.type == "relief";
  }
  if (relief && (rough || finish || relief > 1))
    throw InputError("operations: a relief scene has exactly one operation of type relief",
                     SourceLocation{file});
  if (rough && !finish)
    throw InputError("operations: roughing needs a finishing operation after it",
                     SourceLocation{file});

  if (root.has("part")) {
    s.part = parsePart(root.object("part"), dir);
  } else if (relief) {
    s.part.kind = PartSource::FromRelief;
  } else {
    root.fail("part", "an object {\"mesh\": path} | {\"generate\": name} | {\"from_relief\": true}");
  }
  if (s.part.kind == PartSource::FromRelief && !relief)
    root.fail("part", "a mesh or generated part (\"from_relief\" needs a relief operation)");

  {
    std::string b = root.string("blank");
    BlankSpec spec;
    try {
      spec = BlankSpec::parse(b);
    } catch (const InputError& e) {
      throw InputError(std::string("blank: ") + e.what(), SourceLocation{file});
    }
    if (spec.kind == BlankSpec::Mesh) {
      b = resolve(dir, b);
      if (!fs::is_regular_file(b))
        throw InputError("blank: mesh file not found: " + b, SourceLocation{file});
    }
    s.blank = b;
  }
  // Fixtures (issue 20): BLANK-like strings, mesh paths relative to the scene.
  for (std::string f : root.strings("fixtures")) {
    BlankSpec spec;
    try {
      spec = BlankSpec::parse(f);
    } catch (const InputError& e) {
      throw InputError(std::string("fixtures: ") + e.what(), SourceLocation{file});
    }
    if (spec.kind == BlankSpec::Mesh) {
      f = resolve(dir, f);
      if (!fs::is_regular_file(f))
        throw InputError("fixtures: mesh file not found: " + f, SourceLocation{file});
    }
    s.fixtures.push_back(f);
  }

  if (root.has("machine")) {
    JsonObject m = root.object("machine");
    s.machine.post = m.oneOf("post", {"linuxcnc", "grbl", "fanuc"}, "linuxcnc");
    s.machine.safeZ = m.number("safe_z", s.machine.safeZ);
    s.machine.feed = m.positive("feed", s.machine.feed);
    s.machine.plungeFeed = m.positive("plunge_feed", s.machine.plungeFeed);
    s.machine.spindle = m.positive("spindle", s.machine.spindle);
    s.machine.rapidMmMin = m.positive("rapid_mm_min", s.machine.rapidMmMin);
    s.machine.accelMmS2 = m.nonNegative("accel_mm_s2", s.machine.accelMmS2);
    nlohmann::json prof = nlohmann::json::object();
    prof["rapid_mm_min"] = s.machine.rapidMmMin;
    prof["accel_mm_s2"] = s.machine.accelMmS2;
    bool profileKeys = false;
    for (const char* k : {"name", "axis_rapid", "max_feed_mm_min", "junction_deviation_mm",
                          "tool_change_s", "rapid", "travel", "work_offset"}) {
      if (!m.has(k)) continue;
      prof[k] = m.raw(k);
      profileKeys = true;
    }
    if (m.has("profile")) {
      if (profileKeys) m.fail("profile", "a MACHINE.json path without the profile keys beside it");
      const fs::path p = fs::path(dir) / m.string("profile");
      s.machine.profile = gcode::readMachineProfile(p.lexically_normal().string());
    } else {
      s.machine.profile = gcode::parseMachineProfile(prof.dump(), file + ": machine");
    }
    m.done();
  }
  if (root.has("subroutine_path")) {
    for (const std::string& d : root.strings("subroutine_path"))
      s.subroutinePath.push_back((fs::path(dir) / d).lexically_normal().string());
  }
  {
    if (!root.has("simulation")) root.fail("simulation", "an object with \"voxel\"");
    JsonObject sim = root.object("simulation");
    s.voxel = sim.positive("voxel");
    s.planVoxel = sim.positive("plan_voxel", s.voxel);
    s.raySpacing = sim.positive("ray_spacing", 0);
    s.backend = sim.oneOf("backend", {"auto", "cpu", "cuda"}, "auto");
    s.rapidDogleg = sim.boolean("rapid_dogleg", false);
    sim.done();
  }
  if (root.has("acceptance")) {
    JsonObject a = root.object("acceptance");
    // The keys of SPEC.json (INTERFACES.md); the verify job checks them again.
    for (const char* k : {"max_gouge_mm", "max_scallop_mm", "max_residual_mm"})
      if (a.has(k)) s.acceptance[k] = a.nonNegative(k, 0);
    if (a.has("ignore_uncut")) s.acceptance["ignore_uncut"] = a.boolean("ignore_uncut", false);
    if (a.has("max_collisions"))
      s.acceptance["max_collisions"] = a.nonNegative("max_collisions", 0);
    if (a.has("min_holder_clearance_mm"))
      s.acceptance["min_holder_clearance_mm"] = a.nonNegative("min_holder_clearance_mm", 0);
    a.done();
  }
  if (root.has("render")) {
    JsonObject r = root.object("render");
    s.render = r.boolean("enabled", true);
    if (r.has("views")) {
      s.views = r.strings("views");
      for (size_t i = 0; i < s.views.size(); ++i) {
        const std::string& v = s.views[i];
        if (v != "iso" && v != "top" && v != "front" && v.find(',') == std::string::npos)
          throw InputError(indexPath(r.pathOf("views"), i) +
                               ": expected iso | top | front | \"azimuth,elevation\", got \"" + v +
                               "\"",
                           SourceLocation{file});
      }
    }
    if (r.has("size")) {
      const auto& sz = r.raw("size");
      if (!sz.is_array() || sz.size() != 2 || !sz[0].is_number_integer() ||
          !sz[1].is_number_integer() || sz[0].get<long long>() < 16 ||
          sz[1].get<long long>() < 16 || sz[0].get<long long>() > 8192 ||
          sz[1].get<long long>() > 8192)
        r.fail("size", "[width, height] in pixels, each 16..8192");
      s.width = sz[0].get<int>();
      s.height = sz[1].get<int>();
    }
    r.done();
  }
  root.done();
  return s;
}

Scene loadScene(const std::string& path) {
  std::ifstream probe(path, std::ios::binary);
  if (!probe) throw InputError("cannot read scene file", SourceLocation{path});
  const nlohmann::json j = readJsonFile(path);
  const fs::path abs = fs::absolute(path).lexically_normal();
  try {
    return parseScene(j, abs.string(), abs.parent_path().string());
  } catch (const nlohmann::json::exception& e) {
    // Every value is type-checked before it is read; this is the net under that rule.
    throw InputError(std::string("invalid scene value: ") + e.what(), SourceLocation{path});
  }
}

}  // namespace voxcam::scene
