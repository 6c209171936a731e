// voxcam tool describe TOOL: the parsed generalized cutter, to check a TOOL string.
#include <cstdio>

#include "core/cutter.h"
#include "tools/cli/cli.h"

namespace voxcam::cli {

namespace {

const char* kindName(CutterKind k) {
  switch (k) {
    case CutterKind::Flat: return "flat";
    case CutterKind::Ball: return "ball";
    case CutterKind::Bull: return "bull";
    case CutterKind::Vee: return "vee";
    case CutterKind::Taper: return "taper";
    case CutterKind::Drill: return "drill";
    case CutterKind::Generalized: return "generalized";
  }
  return "?";
}

int runToolDescribe(const std::string& spec) {
  const Cutter c = Cutter::parse(spec);
  const CutterParams& p = c.params();
  constexpr double kDeg = 180.0 / 3.14159265358979323846;
  std::printf("tool: %s\n", spec.c_str());
  std::printf("kind: %s\n", kindName(c.kind()));
  std::printf("describe: %s\n", c.describe().c_str());
  std::printf("R1: %g mm\nR2: %g mm\nbeta1: %g deg\nbeta2: %g deg\nL: %g mm\n", p.R1, p.R2,
              p.beta1 * kDeg, p.beta2 * kDeg, p.L);
  std::printf("radius: %g mm\ndiameter: %g mm\nprofile height: %g mm\n", c.radius(),
              c.diameter(), c.profileHeight());
  std::printf("flute length: %g mm\nshank radius: %g mm\nlength: %g mm\n", c.fluteLength(),
              c.shankRadius(), c.length());
  std::printf("centre cutting: %s\n", c.centreCutting() ? "yes" : "no");
  return 0;
}

}  // namespace

void registerTool(CLI::App& app, Context& ctx) {
  auto* tool = app.add_subcommand("tool", "Cutter tools");
  tool->require_subcommand(1);
  auto spec = std::make_shared<std::string>();
  auto* describe = tool->add_subcommand(
      "describe", "Parse a TOOL string and print the cutter (kind, R1 R2 beta1 beta2 L, radius, "
                  "flute)");
  describe->add_option("TOOL", *spec,
                       "ball:D | flat:D | bull:D:r | vee:D:angle | taper:D:tip_D:angle | "
                       "drill:D[:angle] | JSON {\"R1\":..}, optional @flute_length")
      ->required();
  ctx.on(describe, [spec] { return runToolDescribe(*spec); });
}

}  // namespace voxcam::cli
