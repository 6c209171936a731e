// voxcam mesh check PART [--repair -o OUT.stl]: the CGAL validation report of a mesh.
// Exit 0 when the mesh is a valid solid (after repair, with --repair), 2 when it is not: an
// invalid part is bad input for every other command.
#include <cstdio>

#include "core/errors.h"
#include "core/mesh.h"
#include "core/mesh_check.h"
#include "tools/cli/cli.h"

namespace voxcam::cli {

namespace {

struct MeshCheckCliOptions {
  std::string part, out;
  bool repair = false;
  bool noSelfIntersections = false;
};

int runMeshCheck(const MeshCheckCliOptions& o) {
  Mesh mesh = loadMesh(o.part);
  MeshCheckOptions copts;
  copts.selfIntersections = !o.noSelfIntersections;
  MeshReport report = checkMesh(mesh, copts);
  std::printf("%s\n", report.summary().c_str());
  if (o.repair) {
    const RepairResult r = repairMesh(mesh);
    std::printf("repair: removed %zu degenerate and %zu duplicate faces, flipped %zu faces%s\n",
                r.removedDegenerate, r.removedDuplicates, r.flippedFaces,
                r.reversedWhole ? ", reversed the whole mesh (was inside out)" : "");
    report = checkMesh(mesh, copts);
    std::printf("after repair:\n%s\n", report.summary().c_str());
    saveStl(mesh, o.out);
    std::printf("wrote %s\n", o.out.c_str());
  }
  std::fflush(stdout);
  if (!report.valid()) {
    const auto problems = report.problems();
    std::string what = "not a valid solid";
    if (!problems.empty()) what += ": " + problems.front();
    if (problems.size() > 1) what += " (+" + std::to_string(problems.size() - 1) + " more)";
    throw InputError(what, o.part);
  }
  return 0;
}

}  // namespace

void registerMesh(CLI::App& app, Context& ctx) {
  auto* mesh = app.add_subcommand("mesh", "Mesh tools");
  mesh->require_subcommand(1);
  auto o = std::make_shared<MeshCheckCliOptions>();
  auto* check = mesh->add_subcommand(
      "check", "Check that a mesh is a closed, consistently oriented, non-self-intersecting "
               "solid (exit 0 valid, 2 invalid)");
  check->add_option("PART", o->part, "Mesh file (STL, OBJ, PLY, 3MF)")->required();
  auto* out = check->add_option("-o,--output", o->out, "Where --repair writes the repaired STL");
  check->add_flag("--repair", o->repair,
                  "Fix what is safe (orientation, duplicate and degenerate faces); needs -o")
      ->needs(out);
  check->add_flag("--no-self-intersections", o->noSelfIntersections,
                  "Skip the self-intersection test (faster on large meshes)");
  ctx.on(check, [o] {
    return withOutputs({{o->out, false, "-o"}}, [&] { return runMeshCheck(*o); });
  });
}

}  // namespace voxcam::cli
