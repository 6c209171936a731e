#pragma once
// The render plugin module (voxcam-render.so): render/'s job entry points behind one C symbol, so
// the CLI loads OSMesa (LLVM) and OpenCV imgcodecs only for the commands that draw images
// (render, report, verify and run without --no-render). The module holds render/'s own code only;
// core, gcode and simulator symbols resolve against the executable, which exports them, so there
// is one copy of every global (progress mode, memory budget, the Ctrl-C flag).
#include <string>
#include <utility>
#include <vector>

#include "render/render_job.h"
#include "render/report_job.h"

namespace voxcam::render {

struct ModuleApi {
  int version;  // kModuleApiVersion
  std::vector<std::string> (*runRenderJob)(const RenderJobOptions&);
  std::vector<std::string> (*runReportJob)(const ReportJobOptions&);
  std::pair<int, int> (*parseSize)(const std::string&);
};

inline constexpr int kModuleApiVersion = 1;
inline constexpr const char* kRenderModule = "voxcam-render.so";
// The module's one exported symbol: `const ModuleApi* voxcam_render_module_v1()`.
inline constexpr const char* kRenderModuleEntry = "voxcam_render_module_v1";

}  // namespace voxcam::render
