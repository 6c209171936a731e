#pragma once
// `voxcam run SCENE` as a library call: build or load the part, plan (rough + finish, or relief)
// or take the scene's G-code, verify the program against the part on the blank
// (simulator/verify_job.h), render the images and the report (render/report_job.h), into outDir:
//   <name>.ngc, part.stl, metrics.json (+ "scene", "timing_s.plan"), junit.xml, *.png,
//   report.html, stock.vxs, deviation.bin.
#include <nlohmann/json.hpp>
#include <string>

#include "core/parallel.h"
#include "tools/scene/scene.h"

namespace voxcam::scene {

struct RunOptions {
  std::string outDir;          // empty: out/<scene name>
  std::string backend;         // empty: the scene's simulation.backend; else auto|cpu|cuda
  bool render = true;          // false: no images, no report (also when the scene says so)
  bool progress = true;
};

struct RunResult {
  nlohmann::json metrics;
  bool pass = false;
  std::string outDir, gcodePath, reportPath;  // reportPath empty when not rendered
};

// Throws InputError / UsageError / ResourceError as the steps do.
RunResult runScene(const Scene& scene, const RunOptions& opts);

}  // namespace voxcam::scene
