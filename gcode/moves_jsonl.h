#pragma once
// `voxcam gcode moves` output: one JSON object per Move (INTERFACES.md).
#include <ostream>
#include <string>

#include "gcode/interpreter.h"
#include "gcode/move.h"

namespace voxcam::gcode {

// Writes one Move as a JSON line (with '\n'): line, kind, from, to [x,y,z,a], feed, tool and,
// for arcs only, center, plane, dir, turns.
void writeMoveJsonl(std::ostream& out, const Move& m);

// A sink that writes every move as a JSON line.
class JsonlMoveSink : public MoveSink {
 public:
  explicit JsonlMoveSink(std::ostream& out) : out_(out) {}
  void onMove(const Move& m) override {
    writeMoveJsonl(out_, m);
    ++count_;
  }
  size_t count() const { return count_; }

 private:
  std::ostream& out_;
  size_t count_ = 0;
};

// Interprets `gcodePath` and writes its moves to `jsonlPath` through a temporary file renamed
// on success: a program with an error writes no moves file (the InputError propagates).
// Returns the number of moves written.
size_t writeMovesJsonlFile(const std::string& gcodePath, const std::string& jsonlPath,
                           const InterpreterOptions& opts = {});

}  // namespace voxcam::gcode
