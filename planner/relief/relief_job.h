#pragma once
// The `voxcam relief` job as a library call (the CLI and `voxcam run` only map options onto this
// struct): image → gray → smoothing → heights → (elliptic arch) → B-spline surface → inverse-offset
// CL points → rough + finish passes → flat 3-axis or cylinder-wrapped 4-axis (X, A, Z) G-code, and
// optionally the target part as a watertight STL. Conventions: ../shared/INTERFACES.md "Relief".
// Lives in its own library (voxcam_relief, planner/relief/) because image decoding needs OpenCV
// imgcodecs, which the planner proper must not link (DESIGN.md dependency boundary).
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

namespace voxcam::relief {

struct ReliefJobOptions {
  std::string imagePath;
  double width = 0;                     // mm (image columns along +X)
  std::optional<double> height;         // mm; default width·rows/cols
  double depth = 0;                     // mm (black cut to −depth)
  bool invert = false;
  double gamma = 1.0;
  std::string tool;                     // finishing TOOL string
  double stepover = 0;                  // mm
  std::optional<double> scallop;        // mm: stepover from a scallop target instead
  std::string roughTool;                // empty: no roughing
  double stepdown = 0, allowance = 0;   // roughing
  std::optional<double> cylinderRadius; // mm: 4-axis about X
  bool fullWrap = false;
  std::string smooth = "paper";         // paper | gauss:SIGMA | median:K | none
  std::string wrap = "exact";           // paper | exact
  std::string arch;                     // "" | "ellipse:a,b[,rot]" (section III.A)
  double chordTol = 0.005;              // mm, step length by chord deviation
  double safeZ = 5;                     // mm above the top surface (flat) / radius (cylinder)
  double feed = 1000, plungeFeed = 300, rpm = 12000;
  std::string post = "linuxcnc";
  std::string outPath;                  // G-code
  std::string partOut;                  // optional STL of the target part
  bool progress = true;
  // Added by the relief implementation (issue 7):
  std::string direction = "u";          // passes along u (X) or v (image rows: Y / around A)
  double gridSpacing = 0;               // mm, fine grid for the inverse offset; 0: the pixel size
  std::string surfaceGrid;              // B-spline control grid "NUxNV"; empty: one per pixel
  double roughStepover = 0;             // mm; 0: 40 % of the roughing tool's diameter
  bool inverseTime = false;             // G93 feeds for moves that turn A (on anyway for v passes on a cylinder)
  double baseThickness = 2;             // mm of block below the deepest point (flat --part-out)
  // The summary's cycle_time_s posts every move once more (about a sixth of a 2000 x 2000 job's
  // CPU time): callers that discard the summary turn it off (cycle_time_s is then null).
  bool estimateCycle = true;
};

// Writes outPath (and partOut) under temporary names renamed on success; returns a summary
// (points, passes, size, cycle estimate). Throws InputError (bad image, options) naming the input.
nlohmann::json runReliefJob(const ReliefJobOptions& opts);

}  // namespace voxcam::relief
