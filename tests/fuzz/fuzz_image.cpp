// libFuzzer target: image input of the relief planner (planner/relief/image_header.h, the header
// check that refuses absurd sizes before decoding, and image_load.h, OpenCV's decoders behind it).
// OpenCV itself is not instrumented (Debian's build): ASan still sees its heap through the
// interceptors, libFuzzer gets no coverage from inside it.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "planner/relief/image_header.h"
#include "planner/relief/image_load.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  voxcam::fuzz::quiet();
  voxcam::fuzz::expectClean(
      [&] { (void)voxcam::relief::parseImageHeader(data, size, "fuzz.img"); });
  voxcam::fuzz::expectClean([&] {
    const std::vector<uint8_t> bytes(data, data + size);
    (void)voxcam::relief::decodeGrayImage(bytes, "fuzz.img");
  });
  return 0;
}
