// libFuzzer target: the string parsers of the command line — TOOL (core/cutter.h, including its
// JSON object form through nlohmann-json), BLANK (core/blank_spec.h) and byte sizes for
// --max-memory (core/memory.h). The first byte picks the parser.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "core/blank_spec.h"
#include "core/cutter.h"
#include "core/memory.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  voxcam::fuzz::quiet();
  if (size == 0) return 0;
  const std::string s(reinterpret_cast<const char*>(data) + 1, size - 1);
  switch (data[0] % 3) {
    case 0:
      voxcam::fuzz::expectClean([&] {
        const voxcam::Cutter c = voxcam::Cutter::parse(s);
        // A parsed tool must answer with finite numbers.
        if (!std::isfinite(c.radius()) || !std::isfinite(c.profileHeight()) ||
            !std::isfinite(c.heightAt(0.5 * c.radius())) || !std::isfinite(c.length())) {
          std::fprintf(stderr, "fuzz: tool '%s' has non-finite geometry\n", s.c_str());
          std::abort();
        }
        (void)c.describe();
        (void)c.signedDistanceLocal(0.5 * c.radius(), 0.5 * c.profileHeight());
      });
      break;
    case 1:
      voxcam::fuzz::expectClean([&] {
        const voxcam::BlankSpec b = voxcam::BlankSpec::parse(s);
        (void)b.describe();
        (void)b.bounds();
      });
      break;
    default:
      voxcam::fuzz::expectClean([&] { (void)voxcam::parseByteSize(s); });
      break;
  }
  return 0;
}
