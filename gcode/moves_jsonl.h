#pragma once
// `voxcam gcode moves` output: one JSON object per Move (INTERFACES.md).
#include <ostream>
#include <string>

#include "gcode/interpreter.h"
#include "gcode/move.h"

namespace voxcam::gcode {

// One Move as a JSON line (with '\n'): line, kind, from, to [x,y,z,a], (from_bc, to_bc [b,c]
// when `withBC`), feed, tool and, for arcs only, center, plane, dir, turns. Numbers have at most
// 9 decimals.
void appendMoveJsonl(std::string& s, const Move& m, bool withBC = false);
void writeMoveJsonl(std::ostream& out, const Move& m, bool withBC = false);

// Whether the program turns B or C in any move (INTERFACES.md: then every move carries
// from_bc/to_bc). A cheap text scan first; only a program with B/C letters is interpreted.
bool programMovesBC(const std::string& gcodePath, const InterpreterOptions& opts = {});

// A sink that writes every move as a JSON line, through a 1 MiB buffer: call flush() after the
// run (the destructor does not write).
class JsonlMoveSink : public MoveSink {
 public:
  explicit JsonlMoveSink(std::ostream& out, bool withBC = false) : out_(out), withBC_(withBC) {
    buf_.reserve((size_t(1) << 20) + 4096);
  }
  void onMove(const Move& m) override;
  void flush();
  size_t count() const { return count_; }

 private:
  std::ostream& out_;
  bool withBC_;
  std::string buf_;
  size_t count_ = 0;
  Vec4d lastTo_ = Vec4d::Zero();
  std::string lastToText_;  // the text of lastTo_
};

// Interprets `gcodePath` and writes its moves to `jsonlPath` through a temporary file renamed
// on success: a program with an error writes no moves file (the InputError propagates).
// Returns the number of moves written.
size_t writeMovesJsonlFile(const std::string& gcodePath, const std::string& jsonlPath,
                           const InterpreterOptions& opts = {});

}  // namespace voxcam::gcode
