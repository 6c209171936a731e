#pragma once
// The `voxcam verify` job as a library call (the CLI and `voxcam run` only map options onto this
// struct): simulate the program on the blank (simulate_job.h), measure the cut stock against the
// part (measure.h), apply the spec (acceptance.h) and write into outDir, each file under a
// temporary name renamed on success:
//   metrics.json  INTERFACES.md (all keys), plus
//                 "inputs": {"gcode": abs path, "part": abs path, "part_surface": bool,
//                            "blank": BLANK string (auto resolved),
//                            "tools": [TOOL strings as given], "units_in": "mm"|"inch"},
//                 "uncertainty_mm": the measurement error bound at this voxel size,
//                 "deviation_histogram": {"min_mm": .., "bin_mm": .., "counts": [..]},
//                 "findings" (as simulate writes them),
//                 "timing_s": {"load", "simulate", "measure", "render": 0, "load_steps":
//                   {"part_read", "mesh_check", "fixtures", "program", "blank"} (parts of load),
//                   "measure_steps": {"setup", "samples"} (parts of measure)};
//   junit.xml     one testcase per check;
//   stock.vxs     the cut stock with attribution (stock_io.h);
//   deviation.bin the part-surface samples: per sample x y z nx ny nz deviation_mm (float32 ×7)
//                 and the source line that last cut nearest it (int32, 0 = none), little endian,
//                 after a header "VXDEV1\0\0" + uint64 count. render/ reads it.
// Rendering and the report are not done here (render/report_job.h does them from outDir).
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/mesh.h"
#include "core/parallel.h"
#include "simulator/job_common.h"

namespace voxcam::simulator {

struct VerifyJobOptions {
  std::string gcodePath;
  std::string partPath;            // part mesh (mm)
  // The mesh read from partPath already (voxcam run: the one the planner used): not read again.
  std::shared_ptr<const Mesh> partMesh;
  // The part is an open surface single-valued in Z (--part-surface): measured as the solid below
  // it (core/surface_solid.h). Without it, an open part that is such a surface is taken the same
  // way with a one-line notice; any other open part is an error.
  bool partSurface = false;
  std::string blank;               // BLANK string
  std::string outDir;
  std::vector<std::string> tools;  // as SimulateJobOptions::tools
  double voxel = 0;                // mm
  std::string unitsIn = "mm";
  ProgramSetup program;            // as SimulateJobOptions::program
  std::string specPath;            // SPEC.json; empty: defaults of acceptance.h (or `spec`)
  std::optional<nlohmann::json> spec;  // inline spec (scenes); wins over specPath
  Backend backend = Backend::Auto;
  // The measurement's own backend where it differs (voxcam run's auto: the CPU, issue 24); unset:
  // `backend`.
  std::optional<Backend> measureBackend;
  bool progress = true;
  CollisionSetup collide;  // fixtures, tool library, clearance, dogleg (job_common.h)
};

struct VerifyResult {
  nlohmann::json metrics;  // what metrics.json holds
  bool pass = false;       // metrics["verdict"] == "pass"
};

// Throws InputError (bad program, part, blank, tool or spec), UsageError, ResourceError.
VerifyResult runVerifyJob(const VerifyJobOptions& opts);

}  // namespace voxcam::simulator
