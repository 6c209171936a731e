// voxcam relief: image -> relief toolpath, flat or wrapped on a cylinder (issue 7).
#include "tools/cli/cli.h"

namespace voxcam::cli {

namespace {

struct ReliefOptions {
  std::string image, tool, smooth = "paper", wrap = "paper", partOut, out;
  double width = 0, height = 0, depth = 0, stepover = 0, cylinderRadius = 0;
  bool invert = false, fullWrap = false;
};

int runRelief(const ReliefOptions& opts, Context& ctx) {
  (void)opts;
  (void)ctx;
  notImplemented("relief", 7);
}

}  // namespace

void registerRelief(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<ReliefOptions>();
  auto* cmd = app.add_subcommand(
      "relief", "Cut an image as a relief: white stays at the surface, black is cut to --depth");
  cmd->add_option("--image", o->image, "Grey-scale image (PNG, JPEG, ...)")->required();
  cmd->add_option("--width", o->width, "Relief width along X, mm")
      ->required()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--height", o->height, "Relief height, mm (default: width * rows / cols)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--depth", o->depth, "Depth of black, mm")->required()->check(CLI::PositiveNumber);
  cmd->add_option("--tool", o->tool, "TOOL (e.g. ball:1, vee:6:60)")->required();
  cmd->add_option("--stepover", o->stepover, "Stepover, mm")
      ->required()
      ->check(CLI::PositiveNumber);
  auto* cyl = cmd->add_option("--cylinder-radius", o->cylinderRadius,
                              "Wrap on a cylinder of this radius around X (4-axis, A), mm")
                  ->check(CLI::PositiveNumber);
  cmd->add_option("--smooth", o->smooth, "Image smoothing: paper | gauss:SIGMA | median:K | none")
      ->check([](const std::string& s) -> std::string {
        if (s == "paper" || s == "none" || s.rfind("gauss:", 0) == 0 || s.rfind("median:", 0) == 0)
          return {};
        return "expected paper, gauss:SIGMA, median:K or none";
      });
  cmd->add_option("--wrap", o->wrap, "Cylindrical wrap: paper | exact")
      ->needs(cyl)
      ->check(CLI::IsMember({"paper", "exact"}));
  cmd->add_flag("--invert", o->invert, "Swap black and white");
  cmd->add_flag("--full-wrap", o->fullWrap, "Scale the image height to the full circumference")
      ->needs(cyl);
  cmd->add_option("--part-out", o->partOut, "Also write the target relief solid as STL");
  cmd->add_option("-o,--output", o->out, "Output G-code file")->required();
  ctx.on(cmd, [o, &ctx] { return runRelief(*o, ctx); });
}

}  // namespace voxcam::cli
