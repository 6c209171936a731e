#pragma once
// Posts: a Toolpath written as G-code for LinuxCNC, grbl or Fanuc controls — header comments with
// the tool list, units, preamble, tool change, spindle, coolant, safe retracts, modal motion with
// suppressed unchanged words, footer; optional arc fitting (G2/G3) and inverse time (G93).
#include <iosfwd>
#include <string>

#include "gcode/move.h"
#include "gcode/toolpath.h"

namespace voxcam::gcode {

enum class PostDialect { LinuxCNC, Grbl, Fanuc };

struct PostOptions {
  PostDialect dialect = PostDialect::LinuxCNC;
  int decimals = 4;                // digits after the point for lengths and feeds (0..9)
  bool arcFitting = false;         // fit runs of XY feed points to G2/G3
  double arcTolerance = 0.005;     // mm: every point and the arc between points within this
  bool inverseTimeRotary = false;  // G93 for feed moves that turn A (formula in post.cpp)
  bool inch = false;               // G20 and inch words (the Toolpath stays in mm)
  std::string programName;         // header comment; Fanuc O number if it is all digits
  // For the tests and benchmarks that compare paths (the output is the same either way):
  size_t chunkItems = 0;     // blocks per parallel chunk; 0: automatic (2048..16384)
  bool serialBuild = false;  // the one-point-at-a-time build loop instead of the parallel one
};

// Writes the program (the text of chunks of 16384 blocks is formatted on all threads, each from
// the modal state the blocks before it leave; PostOptions::chunkItems sets the chunk, for
// tests: the output is the same for every size). Throws UsageError for bad options (decimals outside 0..9, tolerance <= 0),
// InputError for a Toolpath with non-finite coordinates or feeds <= 0.
void writeProgram(const Toolpath& tp, const PostOptions& opts, std::ostream& out);
// The same text as one string (the chunks joined on all threads): writeProgram into memory.
std::string programText(const Toolpath& tp, const PostOptions& opts);
// The same into a file, written under a temporary name and renamed, so a failure leaves no
// partial file. Throws ResourceError when the file cannot be written.
void writeProgramFile(const Toolpath& tp, const PostOptions& opts, const std::string& path);

// The moves a controller makes running writeProgram's output, before the words are rounded to
// `decimals` (start at the origin as the interpreter's default start state; tool, feed, spindle
// and arcs as written). What a round trip must reproduce; also lets the simulator replay a
// Toolpath without text.
MoveList postedMoves(const Toolpath& tp, const PostOptions& opts);

// Header comment describing a tool spec the way Fusion posts do, e.g. "T1 D=6 CR=3 - BALL END
// MILL" for ("ball:6", 1); an unparsable spec is kept verbatim after the number.
std::string toolHeaderComment(int tool, const std::string& toolSpec);

}  // namespace voxcam::gcode
