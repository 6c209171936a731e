#pragma once
// SWEEP.json (../shared/INTERFACES.md, README "Sweeps"): a base scene and the keys to vary by
// their scene path, as a full grid ("vary") or an explicit list ("variants"), or a list of
// G-code programs to verify against one part ("programs"). Every variant is built and checked
// as a scene when the sweep is loaded, so a bad key or value is refused, naming its variant and
// path, before anything runs.
//
//   {"scene": "base.json",                        relative to the sweep file
//    "vary": {"operations[1].stepover": [0.2, 0.3], "tools.T2": ["ball:3", "ball:4"]},
//      | "variants": [{"operations[1].stepover": 0.2}, {...}]
//      | "programs": ["a.ngc", ...]  with "scene", or "part", "blank", "tools", "simulation",
//                                    "acceptance", "machine", "units_in" given here
//    "set": {"simulation.voxel": 0.4},            applied to every variant first (optional)
//    "objective": "cycle_time_s" | {"metric": "scallop.max_mm", "goal": "min" | "max"},
//    "render": true,                              per-variant images and report.html
//    "slurm": {"partition": "cpu", "time": "00:30:00", "mem": "8G", "account": "cam",
//              "gres": "gpu:1", "cpus_per_task": 4, "max_parallel": 16}}
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "tools/scene/scene.h"

namespace voxcam::sweep {

struct Objective {
  std::string metric = "cycle_time_s";  // a dotted metrics.json path
  bool minimize = true;
};

struct SlurmOptions {
  std::string partition, time, mem, account, gres;
  int cpusPerTask = 1;
  int maxParallel = 0;  // 0: no %P limit
};

struct Variant {
  std::vector<std::pair<std::string, nlohmann::json>> params;  // key path → value, in key order
};

struct Sweep {
  std::string file;  // the sweep file (absolute)
  std::string name;  // the sweep file's stem
  // The base scene document; its file names it in errors and its folder resolves relative paths.
  nlohmann::json scene;
  std::string sceneFile, sceneDir;
  std::vector<std::pair<std::string, nlohmann::json>> set;  // fixed overrides, before the params
  std::vector<std::string> keys;                            // every varied key, in order
  std::vector<Variant> variants;
  bool programs = false;  // a list of programs: the one key is "gcode"
  Objective objective;
  std::optional<bool> render;  // unset: the scene's own render.enabled
  SlurmOptions slurm;
};

// Reads SWEEP.json, expands it into variants and checks each as a scene (buildVariant).
// Throws InputError: the sweep's own keys by path, a variant's scene error prefixed with
// "variant K (key=value, ...)".
Sweep loadSweep(const std::string& path);

// The scene document of variant k: the base, `set`, then the variant's params.
nlohmann::json variantDocument(const Sweep& s, size_t k);
// Variant k as a checked scene. Throws InputError "variant K (params): <scene error>".
scene::Scene buildVariant(const Sweep& s, size_t k);
// "operations[1].stepover=0.2, tools.T2=\"ball:3\"".
std::string describeParams(const Variant& v);

// The resolved sweep as stored in DIR/sweep.json, and back (throws InputError naming `file`).
nlohmann::json sweepToJson(const Sweep& s);
Sweep sweepFromJson(const nlohmann::json& j, const std::string& file);

}  // namespace voxcam::sweep
