// Entry point of the render plugin module (render_module.h).
#include "render/render_module.h"

#include "render/renderer.h"

extern "C" __attribute__((visibility("default"))) const voxcam::render::ModuleApi*
voxcam_render_module_v1() {
  static const voxcam::render::ModuleApi api{
      voxcam::render::kModuleApiVersion, &voxcam::render::runRenderJob,
      &voxcam::render::runReportJob, &voxcam::render::parseSize};
  return &api;
}
