#pragma once
// `voxcam gcode moves` output: one JSON object per Move (INTERFACES.md).
#include <ostream>
#include <vector>
#include <string>
#include <utility>

#include "gcode/interpreter.h"
#include "gcode/move.h"

namespace voxcam::gcode {

// One Move as a JSON line (with '\n'): line, kind, from, to [x,y,z,a], (from_bc, to_bc [b,c]
// when `withBC`), feed, tool and, for arcs only, center, plane, dir, turns. Numbers have at most
// 6 decimals (1 nm).
void appendMoveJsonl(std::string& s, const Move& m, bool withBC = false);
void writeMoveJsonl(std::ostream& out, const Move& m, bool withBC = false);

// Whether the program turns B or C in any move (INTERFACES.md: then every move carries
// from_bc/to_bc). A cheap text scan first; only a program with B/C letters is interpreted.
bool programMovesBC(const std::string& gcodePath, const InterpreterOptions& opts = {});

// A sink that writes every move as a JSON line, through a 1 MiB buffer; flush() (or the
// destructor, so a run that stops at an error still writes the moves before it) writes the rest.
// (A second thread making the text while the interpreter runs was tried: on this project's
// 2-vCPU machine it cost more CPU than it saved in wall time.)
class JsonlMoveSink : public MoveSink {
 public:
  explicit JsonlMoveSink(std::ostream& out, bool withBC = false);
  ~JsonlMoveSink() override { flush(); }
  JsonlMoveSink(const JsonlMoveSink&) = delete;
  JsonlMoveSink& operator=(const JsonlMoveSink&) = delete;
  void onMove(const Move& m) override;
  void flush();
  size_t count() const { return count_; }

 private:
  std::ostream& out_;
  bool withBC_;
  size_t count_ = 0;
  std::string buf_;
  // The caches of the last "to" and feed (a program's moves are continuous, feeds rarely change).
  Vec4d lastTo_ = Vec4d::Zero();
  std::string lastToText_;
  std::pair<double, std::string> feedText_{0.0, std::string()};
};

// Interprets `gcodePath` and writes its moves to `jsonlPath` through a temporary file renamed
// on success: a program with an error writes no moves file (the InputError propagates).
// Returns the number of moves written.
size_t writeMovesJsonlFile(const std::string& gcodePath, const std::string& jsonlPath,
                           const InterpreterOptions& opts = {});

}  // namespace voxcam::gcode
