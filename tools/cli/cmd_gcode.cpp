// voxcam gcode moves FILE.ngc [--units-in mm|inch] [--dialect ...] --jsonl OUT.jsonl
// One JSON object per canonical move (INTERFACES.md). Implemented with the interpreter (issue 3).
#include "tools/cli/cli.h"

#include <iostream>

#include "gcode/interpreter.h"
#include "gcode/moves_jsonl.h"

namespace voxcam::cli {

namespace {

struct GcodeMovesOptions {
  std::string file;
  std::string unitsIn = "mm";
  std::string dialect = "linuxcnc";
  std::string jsonl;
  std::vector<std::string> subroutinePath;
};

int runGcodeMoves(const GcodeMovesOptions& opts, Context& ctx) {
  (void)ctx;
  gcode::InterpreterOptions io;
  io.defaultUnits = opts.unitsIn == "inch" ? gcode::Units::Inch : gcode::Units::Mm;
  io.dialect = opts.dialect == "fanuc"  ? gcode::Dialect::Fanuc
               : opts.dialect == "grbl" ? gcode::Dialect::Grbl
                                        : gcode::Dialect::LinuxCNC;
  io.subroutinePath = opts.subroutinePath;
  if (opts.jsonl == "-") {
    gcode::Interpreter interp(io);
    gcode::JsonlMoveSink sink(std::cout, gcode::programMovesBC(opts.file, io));
    interp.runFile(opts.file, sink);
    sink.flush();  // main flushes and checks stdout after every command
  } else {
    gcode::writeMovesJsonlFile(opts.file, opts.jsonl, io);
  }
  return 0;
}

}  // namespace

void registerGcode(CLI::App& app, Context& ctx) {
  auto* gcode = app.add_subcommand("gcode", "G-code tools");
  gcode->require_subcommand(1);

  auto opts = std::make_shared<GcodeMovesOptions>();
  auto* moves = gcode->add_subcommand(
      "moves", "Interpret a G-code program and write its canonical moves as JSON lines");
  moves->add_option("FILE", opts->file, "G-code program (.ngc, .nc, .tap, .gcode)")
      ->required();
  moves->add_option("--units-in", opts->unitsIn,
                    "Units at program start, before any G20/G21 (default mm)")
      ->check(CLI::IsMember({"mm", "inch"}));
  moves->add_option("--dialect", opts->dialect, "Controller dialect (default linuxcnc)")
      ->check(CLI::IsMember({"linuxcnc", "fanuc", "grbl"}));
  moves->add_option("--subroutine-path", opts->subroutinePath,
                    "Folder searched for name.ngc of an o<name> call the program does not "
                    "define, after the program's own folder; repeatable");
  moves->add_option("--jsonl", opts->jsonl, "Output: one JSON object per move ('-' for stdout)")
      ->required();
  ctx.on(moves, [opts, &ctx] {
    return withOutputs({{opts->jsonl, false, "--jsonl"}},
                       [&] { return runGcodeMoves(*opts, ctx); });
  });
}

}  // namespace voxcam::cli
