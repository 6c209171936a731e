#pragma once
// render/'s job entry points for the CLI: linked into the executable when it is built with
// VOXCAM_RENDER_LINKED (sanitizer builds), else from the voxcam-render.so module beside it
// (render/render_module.h), loaded on first use. Throws ResourceError when the module is missing.
#include "render/render_module.h"

namespace voxcam::cli {

const render::ModuleApi& renderApi();

}  // namespace voxcam::cli
