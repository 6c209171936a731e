#pragma once
// Optional heavy libraries (OpenCV imgcodecs, OSMesa) live in small plugin modules loaded only by
// the commands that need them, so every other command starts without their ~150 shared libraries.
// A module is found beside the running executable (/proc/self/exe), or in the folder given to
// setModuleDir (the CLI passes $VOXCAM_MODULE_DIR).
#include <string>

namespace voxcam {

// dlopen's FILE (e.g. "voxcam-imgcodecs.so") once per process and returns its symbol NAME.
// Throws ResourceError naming the module, what it is for and where it was looked for.
void* moduleSymbol(const std::string& file, const char* name, const std::string& purpose);

// Where modules are looked for from now on; empty: beside the executable (the default).
void setModuleDir(const std::string& dir);

}  // namespace voxcam
