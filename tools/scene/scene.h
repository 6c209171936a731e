#pragma once
// Scenes: one JSON file describing a whole plan-and-verify job (`voxcam run SCENE`). Paths inside
// are relative to the scene file. Every key is checked (json_reader.h): an unknown key or a bad
// value is an InputError naming the key path and what was expected. Annotated example: README.md
// ("Scenes"); the bundled scenes are in scenes/*.json.
//
//   {
//     "name": "freeform_mold",                  optional, default: the file's stem
//     "description": "...",                     optional
//     "part": {"mesh": "parts/x.stl"}           a mesh file (mm), or
//           | {"generate": "freeform_mold"}      a built-in part (scene_parts.h), or
//           | {"from_relief": true}              the relief operation's target part
//     "blank": "box:x0,y0,z0,x1,y1,z1" | "cyl:x0,x1,r" | "mesh path"
//     "fixtures": ["box:...", "vise.stl"],       optional: never to be touched (issue 20)
//     "tools": {"T1": "ball:6.35", "T2": TOOL},  TOOL strings or objects (INTERFACES.md)
//     "operations": [                           in order; or "gcode" instead
//        {"type": "rough",  "tool": "T1", "stepdown": 3, "stepover": 2.5, "allowance": 0.3},
//        {"type": "finish", "tool": "T2", "stepover": 0.4 | "scallop": 0.01, "angle": 0,
//         "milling": "zigzag" | "climb" | "conventional",
//         "strategy": "raster" | "steep_and_shallow",  steep_and_shallow: raster on the cells
//         "steep_angle": 45, "contour_step": 0.2},     flatter than steep_angle, constant-z
//                                                     contours contour_step apart on the others
//        {"type": "relief", "tool": "T1", "image": "img.png", "width": 60, "depth": 2,
//         "stepover": 0.3, "cylinder_radius": 15, "wrap": "exact" | "paper", ...}
//     ],
//     "gcode": "program.ngc",                    verify this program instead of planning
//     "units_in": "mm" | "inch",                 units at program start (gcode)
//     "machine": {"post": "linuxcnc", "safe_z": 5, "feed": 1000, "plunge_feed": 300,
//                 "spindle": 10000, "rapid_mm_min": 5000, "accel_mm_s2": 0,
//                 MACHINE.json keys (travel, axis_rapid, tool_change_s, rapid, …) |
//                 "profile": "machine.json"},
//     "subroutine_path": ["subs"],               folders for o<name> call files (gcode)
//     "simulation": {"voxel": 0.25, "plan_voxel": 0.25, "ray_spacing": 0.125, "backend": "auto",
//                    "rapid_dogleg": false},
//     "acceptance": {"max_gouge_mm": 0.005, "max_scallop_mm": 0.02, "max_collisions": 0,
//                    "min_holder_clearance_mm": 1, ...},   SPEC.json keys
//     "render": {"enabled": true, "views": ["iso", "top"], "size": [1280, 960]}
//   }
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "gcode/machine_profile.h"
#include "planner/relief/relief_job.h"

namespace voxcam::scene {

struct PartSource {
  enum Kind { MeshFile, Generated, FromRelief };
  Kind kind = MeshFile;
  std::string mesh;       // MeshFile: absolute path
  std::string generator;  // Generated: scene_parts.h name
};

struct Operation {
  std::string type;  // rough | finish | relief
  std::string tool;  // key into Scene::tools ("T2")
  int toolNumber = 1;
  // rough / finish
  double stepdown = 0, stepover = 0, scallop = 0, allowance = 0.3, angleDeg = 0;
  std::string milling = "zigzag";
  // finish: "raster" | "steep_and_shallow" (planner/steep_shallow.h), its steep angle (degrees)
  // and contour step (mm, 0: stepover·sin(steep angle))
  std::string strategy = "raster";
  double steepAngleDeg = 45, contourStep = 0;
  // relief: image, sizes and cutting options (tool, post, feeds and outputs are filled by the run)
  relief::ReliefJobOptions relief;
};

struct Machine {
  std::string post = "linuxcnc";
  double safeZ = std::numeric_limits<double>::quiet_NaN();  // NaN: planner default
  double feed = 1000, plungeFeed = 300, spindle = 10000;
  double rapidMmMin = 5000, accelMmS2 = 0;
  // The machine the program is verified on (gcode/machine_profile.h): the block's profile keys
  // (rapid_mm_min, accel_mm_s2, axis_rapid, travel, tool_change_s, rapid, …) or "profile":
  // "MACHINE.json" (then no other profile key).
  gcode::MachineProfile profile;
};

struct Scene {
  std::string path;  // the scene file (absolute)
  std::string dir;   // its directory: relative paths resolve here
  std::string name, description;
  PartSource part;
  std::string blank;                      // BLANK string (mesh paths made absolute)
  std::vector<std::string> fixtures;      // "fixtures": [BLANK-like strings] (issue 20)
  bool rapidDogleg = false;               // "simulation": {"rapid_dogleg": true}
  std::map<std::string, std::string> tools;  // "T1" -> TOOL string
  std::vector<Operation> operations;
  std::string gcode;                      // absolute; non-empty: verify it instead of planning
  std::string unitsIn = "mm";
  std::vector<std::string> subroutinePath;  // absolute
  Machine machine;
  double voxel = 0.25, planVoxel = 0;     // planVoxel 0: voxel
  // Planner ray spacing (mm); 0: planVoxel / 2. The planner's between-ray tolerance
  // (planner/gouge_free.h, guarantee (2)) shrinks with its square.
  double raySpacing = 0;
  std::string backend = "auto";
  nlohmann::json acceptance = nlohmann::json::object();  // SPEC.json keys
  bool render = true;
  std::vector<std::string> views = {"iso", "top", "front"};
  int width = 1280, height = 960;
};

// Reads and checks a scene file. Throws InputError (bad JSON with line:col, bad key or value
// with its key path, missing files named).
Scene loadScene(const std::string& path);
// The same from a parsed document; `file` names it in errors, `dir` resolves relative paths.
Scene parseScene(const nlohmann::json& j, const std::string& file, const std::string& dir);

}  // namespace voxcam::scene
