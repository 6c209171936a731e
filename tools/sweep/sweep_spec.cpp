#include "tools/sweep/sweep_spec.h"

#include <algorithm>
#include <filesystem>

#include "core/errors.h"
#include "tools/scene/json_reader.h"
#include "tools/sweep/scene_path.h"

namespace fs = std::filesystem;
using nlohmann::json;
using nlohmann::ordered_json;

namespace voxcam::sweep {

namespace {

constexpr size_t kMaxVariants = 100000;

std::string absPath(const std::string& dir, const std::string& p) {
  const fs::path path(p);
  return (path.is_absolute() ? path : fs::path(dir) / path).lexically_normal().string();
}

// Key paths of an object in the order the file wrote them (nlohmann::json sorts its keys).
std::vector<std::string> orderedKeys(const ordered_json& o) {
  std::vector<std::string> keys;
  for (auto it = o.begin(); it != o.end(); ++it) keys.push_back(it.key());
  return keys;
}

// A "key path → value" map of the sweep file, checked as key paths.
std::vector<std::pair<std::string, json>> pathMap(const json& j, const ordered_json& order,
                                                  const std::string& where,
                                                  const std::string& file) {
  if (!j.is_object())
    throw InputError(
        where + ": expected an object of scene key paths, got " + scene::describeJson(j),
        SourceLocation{file});
  std::vector<std::pair<std::string, json>> out;
  for (const auto& key : orderedKeys(order)) {
    try {
      (void)parseKeyPath(key);
    } catch (const InputError& e) {
      throw InputError(where + "." + e.what(), SourceLocation{file});
    }
    out.emplace_back(key, j.at(key));
  }
  return out;
}

Objective parseObjective(scene::JsonObject& root) {
  Objective o;
  if (!root.has("objective")) return o;
  const json& v = root.raw("objective");
  if (v.is_string()) {
    o.metric = v.get<std::string>();
  } else {
    scene::JsonObject obj = root.object("objective");
    o.metric = obj.string("metric");
    o.minimize = obj.oneOf("goal", {"min", "max"}, "min") == "min";
    obj.done();
  }
  if (o.metric.empty() || o.metric.front() == '.' || o.metric.back() == '.' ||
      o.metric.find("..") != std::string::npos ||
      o.metric.find_first_of("[] ") != std::string::npos)
    root.fail("objective", "a metrics.json path such as \"cycle_time_s\" or \"scallop.max_mm\"");
  return o;
}

SlurmOptions parseSlurm(scene::JsonObject& root) {
  SlurmOptions s;
  if (!root.has("slurm")) return s;
  scene::JsonObject o = root.object("slurm");
  s.partition = o.string("partition", "");
  s.time = o.string("time", "");
  s.mem = o.string("mem", "");
  s.account = o.string("account", "");
  s.gres = o.string("gres", "");
  s.cpusPerTask = o.integer("cpus_per_task", 1, 1, 4096);
  s.maxParallel = o.integer("max_parallel", 0, 0, 1000000);
  o.done();
  return s;
}

// The full grid: the first key varies slowest, as nested loops in the order written.
void expandGrid(Sweep& s, const json& vary, const ordered_json& order) {
  const auto keys = pathMap(vary, order, "vary", s.file);
  if (keys.empty())
    throw InputError("vary: expected at least one key path", SourceLocation{s.file});
  size_t total = 1;
  for (const auto& [key, values] : keys) {
    if (!values.is_array() || values.empty())
      throw InputError("vary." + key + ": expected a non-empty array of values, got " +
                           scene::describeJson(values),
                       SourceLocation{s.file});
    total *= values.size();
    if (total > kMaxVariants)
      throw InputError("vary: more than " + std::to_string(kMaxVariants) + " variants",
                       SourceLocation{s.file});
    s.keys.push_back(key);
  }
  for (size_t k = 0; k < total; ++k) {
    Variant v;
    size_t rest = k;
    std::vector<size_t> idx(keys.size());
    for (size_t i = keys.size(); i-- > 0;) {
      idx[i] = rest % keys[i].second.size();
      rest /= keys[i].second.size();
    }
    for (size_t i = 0; i < keys.size(); ++i)
      v.params.emplace_back(keys[i].first, keys[i].second[idx[i]]);
    s.variants.push_back(std::move(v));
  }
}

void expandList(Sweep& s, const json& list, const ordered_json& order) {
  if (!list.is_array() || list.empty())
    throw InputError("variants: expected a non-empty array of {key path: value} objects",
                     SourceLocation{s.file});
  if (list.size() > kMaxVariants)
    throw InputError("variants: more than " + std::to_string(kMaxVariants), SourceLocation{s.file});
  for (size_t k = 0; k < list.size(); ++k) {
    Variant v;
    v.params = pathMap(list[k], order[k], scene::indexPath("variants", k), s.file);
    for (const auto& [key, value] : v.params)
      if (std::find(s.keys.begin(), s.keys.end(), key) == s.keys.end()) s.keys.push_back(key);
    s.variants.push_back(std::move(v));
  }
}

// "programs": each program verified against the part of the base scene (operations dropped)
// or of the part/blank/tools given in the sweep file itself.
void expandPrograms(Sweep& s, scene::JsonObject& root, const std::string& dir) {
  const auto programs = root.strings("programs");
  if (programs.empty()) root.fail("programs", "a non-empty array of G-code paths");
  if (!root.has("scene")) {
    if (!root.has("part") || !root.has("blank"))
      throw InputError(
          "programs: give \"scene\" (a base scene) or \"part\" and \"blank\" "
          "(and \"tools\", \"simulation\") for the programs to be verified against",
          SourceLocation{s.file});
    s.scene = json::object();
    s.scene["name"] = s.name;
    for (const char* k : {"part", "blank", "tools", "simulation", "acceptance", "machine",
                          "units_in", "render", "description"})
      if (root.has(k)) s.scene[k] = root.raw(k);
    s.sceneFile = s.file;
    s.sceneDir = dir;
  }
  s.scene.erase("operations");
  s.scene.erase("gcode");
  s.programs = true;
  s.keys = {"gcode"};
  for (size_t i = 0; i < programs.size(); ++i) {
    const std::string p = absPath(dir, programs[i]);
    if (!fs::is_regular_file(p))
      throw InputError(scene::indexPath("programs", i) + ": file not found: " + p,
                       SourceLocation{s.file});
    Variant v;
    v.params.emplace_back("gcode", p);
    s.variants.push_back(std::move(v));
  }
}

}  // namespace

std::string describeParams(const Variant& v) {
  std::string out;
  for (const auto& [key, value] : v.params)
    out += (out.empty() ? "" : ", ") + key + "=" + scene::describeJson(value);
  return out;
}

json variantDocument(const Sweep& s, size_t k) {
  json doc = s.scene;
  for (const auto& [key, value] : s.set) setAtPath(doc, key, value);
  for (const auto& [key, value] : s.variants.at(k).params) setAtPath(doc, key, value);
  return doc;
}

scene::Scene buildVariant(const Sweep& s, size_t k) {
  const std::string who =
      "variant " + std::to_string(k) + " (" + describeParams(s.variants.at(k)) + "): ";
  try {
    return scene::parseScene(variantDocument(s, k), s.sceneFile, s.sceneDir);
  } catch (const InputError& e) {
    throw InputError(who + e.what(), SourceLocation{s.file});
  } catch (const nlohmann::json::exception& e) {
    throw InputError(who + "invalid scene value: " + e.what(), SourceLocation{s.file});
  }
}

Sweep loadSweep(const std::string& path) {
  std::string text;
  const json j = scene::readJsonFile(path, &text);
  const ordered_json order = ordered_json::parse(text);
  Sweep s;
  s.file = fs::absolute(path).lexically_normal().string();
  s.name = fs::path(path).stem().string();
  const std::string dir = fs::path(s.file).parent_path().string();
  scene::JsonObject root(j, "", s.file);
  const int forms = int(root.has("vary")) + int(root.has("variants")) + int(root.has("programs"));
  if (forms != 1)
    throw InputError(
        "the sweep needs exactly one of \"vary\" (a grid), \"variants\" (a list) "
        "and \"programs\" (G-code to verify)",
        SourceLocation{s.file});
  if (root.has("scene")) {
    s.sceneFile = absPath(dir, root.string("scene"));
    s.scene = scene::readJsonFile(s.sceneFile);
    s.sceneDir = fs::path(s.sceneFile).parent_path().string();
  } else if (!root.has("programs")) {
    root.fail("scene", "the base scene's path");
  }
  if (root.has("vary")) {
    expandGrid(s, root.raw("vary"), order["vary"]);
  } else if (root.has("variants")) {
    const json& list = root.raw("variants");
    expandList(s, list, list.is_array() ? order["variants"] : ordered_json::array());
  } else {
    expandPrograms(s, root, dir);
  }
  if (root.has("set")) s.set = pathMap(root.raw("set"), order["set"], "set", s.file);
  s.objective = parseObjective(root);
  if (root.has("render")) s.render = root.boolean("render", true);
  s.slurm = parseSlurm(root);
  root.done();
  for (size_t k = 0; k < s.variants.size(); ++k) (void)buildVariant(s, k);
  return s;
}

json sweepToJson(const Sweep& s) {
  json j;
  j["format"] = "voxcam-sweep-1";
  j["file"] = s.file;
  j["name"] = s.name;
  j["scene"] = s.scene;
  j["scene_file"] = s.sceneFile;
  j["scene_dir"] = s.sceneDir;
  j["set"] = json::array();
  for (const auto& [key, value] : s.set) j["set"].push_back({key, value});
  j["keys"] = s.keys;
  j["variants"] = json::array();
  for (const auto& v : s.variants) {
    json p = json::array();
    for (const auto& [key, value] : v.params) p.push_back({key, value});
    j["variants"].push_back(p);
  }
  j["programs"] = s.programs;
  j["objective"] = {{"metric", s.objective.metric}, {"goal", s.objective.minimize ? "min" : "max"}};
  if (s.render) j["render"] = *s.render;
  j["slurm"] = {{"partition", s.slurm.partition},
                {"time", s.slurm.time},
                {"mem", s.slurm.mem},
                {"account", s.slurm.account},
                {"gres", s.slurm.gres},
                {"cpus_per_task", s.slurm.cpusPerTask},
                {"max_parallel", s.slurm.maxParallel}};
  return j;
}

Sweep sweepFromJson(const json& j, const std::string& file) {
  try {
    if (j.value("format", "") != "voxcam-sweep-1")
      throw InputError("not a voxcam sweep folder (sweep.json format)", SourceLocation{file});
    Sweep s;
    s.file = j.at("file").get<std::string>();
    s.name = j.at("name").get<std::string>();
    s.scene = j.at("scene");
    s.sceneFile = j.at("scene_file").get<std::string>();
    s.sceneDir = j.at("scene_dir").get<std::string>();
    for (const auto& kv : j.at("set")) s.set.emplace_back(kv.at(0).get<std::string>(), kv.at(1));
    s.keys = j.at("keys").get<std::vector<std::string>>();
    for (const auto& p : j.at("variants")) {
      Variant v;
      for (const auto& kv : p) v.params.emplace_back(kv.at(0).get<std::string>(), kv.at(1));
      s.variants.push_back(std::move(v));
    }
    s.programs = j.at("programs").get<bool>();
    s.objective.metric = j.at("objective").at("metric").get<std::string>();
    s.objective.minimize = j.at("objective").at("goal") == "min";
    if (j.contains("render")) s.render = j.at("render").get<bool>();
    const json& sl = j.at("slurm");
    s.slurm.partition = sl.at("partition").get<std::string>();
    s.slurm.time = sl.at("time").get<std::string>();
    s.slurm.mem = sl.at("mem").get<std::string>();
    s.slurm.account = sl.at("account").get<std::string>();
    s.slurm.gres = sl.at("gres").get<std::string>();
    s.slurm.cpusPerTask = sl.at("cpus_per_task").get<int>();
    s.slurm.maxParallel = sl.at("max_parallel").get<int>();
    return s;
  } catch (const json::exception& e) {
    throw InputError(std::string("damaged sweep.json: ") + e.what(), SourceLocation{file});
  }
}

}  // namespace voxcam::sweep
