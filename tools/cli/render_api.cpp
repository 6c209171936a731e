#include "tools/cli/render_api.h"

#include "core/errors.h"
#if VOXCAM_RENDER_LINKED
#include "render/renderer.h"
#else
#include "planner/relief/module_load.h"
#endif

namespace voxcam::cli {

const render::ModuleApi& renderApi() {
#if VOXCAM_RENDER_LINKED
  static const render::ModuleApi api{render::kModuleApiVersion, &render::runRenderJob,
                                     &render::runReportJob, &render::parseSize};
  return api;
#else
  using Entry = const render::ModuleApi* (*)();
  const auto entry = reinterpret_cast<Entry>(
      moduleSymbol(render::kRenderModule, render::kRenderModuleEntry, "render (OSMesa)"));
  const render::ModuleApi* api = entry();
  if (!api || api->version != render::kModuleApiVersion)
    throw ResourceError("the render module is from another build (API version mismatch)",
                        render::kRenderModule);
  return *api;
#endif
}

}  // namespace voxcam::cli
