#pragma once
// `voxcam render` as a library call: single images of a cut stock (.vxs), coloured by deviation
// against a part or plain, with the part as a ghost and the toolpath (on the stock or alone),
// from any view; or the developed map of a cylinder result. Inputs can come from a result
// directory (its stock.vxs, metrics.json and the part/program its "inputs" name) or be given one
// by one. Each PNG is written under a temporary name and renamed on success.
#include <optional>
#include <string>
#include <vector>

namespace voxcam::render {

struct RenderJobOptions {
  std::string dir;          // result directory (optional): defaults for everything below
  std::string stockPath;    // .vxs; default DIR/stock.vxs
  std::string partPath;     // part mesh; default the part metrics.json names
  std::string gcodePath;    // program for the toolpath; default the one metrics.json names
  std::string metricsPath;  // default DIR/metrics.json when it exists
  std::string unitsIn;      // mm | inch; default metrics inputs.units_in, else mm
  // "iso" | "top" | "front" | ... | "AZ,EL" | "developed" (cylinder results: needs DIR's
  // deviation.bin and a cyl: blank).
  std::vector<std::string> views = {"iso"};
  int width = 1280, height = 960;
  std::string color;  // "deviation" | "material"; empty: deviation when a part is known
  std::optional<double> tolerance;  // mm: both colour limits (overrides the metrics' checks)
  bool ghost = false;               // part as a translucent ghost
  bool toolpath = false;            // overlay the program (implied by an explicit gcodePath)
  bool toolpathOnly = false;        // the toolpath without the stock
  std::string output;  // one view: the PNG path (default DIR/<view>.png); several: a folder
};

// Returns the files written. Throws UsageError (bad combination of options), InputError
// (missing/bad files), ResourceError (no OSMesa context).
std::vector<std::string> runRenderJob(const RenderJobOptions& opts);

}  // namespace voxcam::render
