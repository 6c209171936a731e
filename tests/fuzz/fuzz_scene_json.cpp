// libFuzzer target: the JSON inputs — scene files (tools/scene/scene.h: every key checked, errors
// name the key path) and SPEC.json (simulator/acceptance.h). Each input is parsed by nlohmann-json
// once; a parse error must surface from loadScene as an InputError, so bad JSON also goes through
// loadScene via a scratch file now and then.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "simulator/acceptance.h"
#include "tests/fuzz/fuzz_common.h"
#include "tools/scene/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  voxcam::fuzz::quiet();
  const std::string text(reinterpret_cast<const char*>(data), size);
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded()) {
    if (size % 16 == 0) {  // the file path: read, bad JSON -> InputError with line:col
      const std::string path = "/tmp/voxcam_fuzz_scene_" + std::to_string(getpid()) + ".json";
      {
        std::ofstream f(path, std::ios::binary | std::ios::trunc);
        f << text;
      }
      voxcam::fuzz::expectClean([&] { (void)voxcam::scene::loadScene(path); });
      unlink(path.c_str());
    }
    return 0;
  }
  voxcam::fuzz::expectClean([&] { (void)voxcam::scene::parseScene(j, "fuzz.json", "/tmp"); });
  voxcam::fuzz::expectClean([&] { (void)voxcam::simulator::parseSpec(j, "fuzz SPEC.json"); });
  return 0;
}
