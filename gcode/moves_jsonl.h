#pragma once
// `voxcam gcode moves` output: one JSON object per Move (INTERFACES.md).
#include <ostream>
#include <vector>
#include <thread>
#include <mutex>
#include <deque>
#include <condition_variable>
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

// A sink that writes every move as a JSON line. The text is made and written on a thread of its
// own, batch by batch and in order, while the interpreter goes on (the two take about the same
// time); flush() (or the destructor) waits until everything sent so far is written.
class JsonlMoveSink : public MoveSink {
 public:
  explicit JsonlMoveSink(std::ostream& out, bool withBC = false);
  ~JsonlMoveSink() override;
  JsonlMoveSink(const JsonlMoveSink&) = delete;
  JsonlMoveSink& operator=(const JsonlMoveSink&) = delete;
  void onMove(const Move& m) override {
    batch_.push_back(m);
    ++count_;
    if (batch_.size() >= kBatch) handOff();
  }
  void flush();
  size_t count() const { return count_; }

 private:
  static constexpr size_t kBatch = 8192;
  void handOff();
  void writerLoop();
  void write(const std::vector<Move>& moves);  // writer thread (or the caller without one)

  std::ostream& out_;
  bool withBC_;
  size_t count_ = 0;
  std::vector<Move> batch_;
  std::mutex mu_;
  std::condition_variable wake_, done_;
  std::deque<std::vector<Move>> queue_;  // guarded by mu_
  bool writing_ = false, stop_ = false;  // guarded by mu_
  std::thread thread_;
  // The writer's state: its text buffer and the caches of the last "to" and feed.
  std::string buf_;
  Vec4d lastTo_ = Vec4d::Zero();
  bool haveLast_ = false;
  std::string lastToText_;
  std::pair<double, std::string> feedText_{0.0, std::string()};
};

// Interprets `gcodePath` and writes its moves to `jsonlPath` through a temporary file renamed
// on success: a program with an error writes no moves file (the InputError propagates).
// Returns the number of moves written.
size_t writeMovesJsonlFile(const std::string& gcodePath, const std::string& jsonlPath,
                           const InterpreterOptions& opts = {});

}  // namespace voxcam::gcode
