// libFuzzer target: the G-code lexer, parser and interpreter (gcode/interpreter.h) on arbitrary
// bytes. The first byte picks the start units and the dialect; the rest is the program.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>

#include "gcode/interpreter.h"
#include "tests/fuzz/fuzz_common.h"

namespace {

// Counts moves and checks they are finite (a NaN/Inf move is a silent wrong answer).
class CheckingSink : public voxcam::gcode::MoveSink {
 public:
  size_t n = 0;
  void onMove(const voxcam::gcode::Move& m) override {
    ++n;
    if (!m.to.allFinite() || !m.from.allFinite() || !std::isfinite(m.feed)) {
      std::fprintf(stderr, "fuzz: non-finite move from line %d\n", m.line);
      std::abort();
    }
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  voxcam::fuzz::quiet();
  if (size == 0) return 0;
  voxcam::gcode::InterpreterOptions o;
  o.defaultUnits = (data[0] & 1) ? voxcam::gcode::Units::Inch : voxcam::gcode::Units::Mm;
  const int d = (data[0] >> 1) % 3;
  o.dialect = d == 0   ? voxcam::gcode::Dialect::LinuxCNC
              : d == 1 ? voxcam::gcode::Dialect::Fanuc
                       : voxcam::gcode::Dialect::Grbl;
  o.onWarning = [](const voxcam::gcode::Diagnostic&) {};
  o.maxLoopIterations = 10000;  // the cap itself is tested by the bad-input suite
  // Every tool has a diameter (0.5 .. 8 mm from the first byte), so G41/G42 compensate rather
  // than stop at "no diameter known": the compensation's corner geometry gets fuzzed too.
  o.compDiameter = 0.5 + (data[0] >> 4) * 0.5;
  std::istringstream in(std::string(reinterpret_cast<const char*>(data) + 1, size - 1));
  voxcam::fuzz::expectClean([&] {
    voxcam::gcode::Interpreter interp(o);
    CheckingSink sink;
    interp.run(in, "fuzz.ngc", sink);
  });
  return 0;
}
