#include "planner/relief/relief_job.h"

#include <chrono>
#include <future>

#include "core/errors.h"
#include "gcode/cycle_time.h"
#include "gcode/post.h"
#include "planner/plan_job.h"
#include "planner/relief/image_load.h"
#include "planner/relief/relief_pipeline.h"

namespace voxcam::relief {

nlohmann::json runReliefJob(const ReliefJobOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  if (o.imagePath.empty()) throw UsageError("--image is required", "--image");
  if (o.outPath.empty()) throw UsageError("an output file is required", "-o");
  const gcode::PostDialect dialect = planner::parsePostDialect(o.post);
  auto t = std::chrono::steady_clock::now();
  const LoadedImage img = loadGrayImage(o.imagePath);
  const double loadS = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  ReliefPlan plan = planRelief(img.gray, o);

  gcode::PostOptions po;
  po.dialect = dialect;
  // Passes around A move A and Z together: in G94 a controller applies F to the Z length alone
  // (A would spin uncontrolled), so those programs are written in G93 inverse time.
  po.inverseTimeRotary = o.inverseTime || (plan.cylinder && o.direction == "v");
  po.programName = "voxcam relief";
  // The G-code text, the cycle estimate (which posts the moves once more) and the part STL only
  // read the plan: on a 2-core machine the text runs on this thread while the rest shares a
  // second one (the text is the longest of the three).
  double postS = 0, partS = 0, cycleS = 0;
  auto side = std::async(std::launch::async, [&] {
    if (o.estimateCycle)
      cycleS = gcode::estimateCycleTime(gcode::postedMoves(plan.toolpath, po)).total_s;
    if (!o.partOut.empty()) {
      const auto tp = std::chrono::steady_clock::now();
      saveStl(reliefPartMesh(plan), o.partOut);
      partS = std::chrono::duration<double>(std::chrono::steady_clock::now() - tp).count();
    }
  });
  t = std::chrono::steady_clock::now();
  try {
    gcode::writeProgramFile(plan.toolpath, po, o.outPath);
  } catch (...) {
    side.wait();
    throw;
  }
  postS = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  side.get();  // rethrows a failure of the part or the estimate
  const ReliefStats& s = plan.stats;
  nlohmann::json j;
  j["image"] = {{"path", o.imagePath},
                {"cols", s.cols},
                {"rows", s.rows},
                {"format", img.format},
                {"bit_depth", img.bitDepth},
                {"channels", img.channels}};
  j["size_mm"] = {s.width, s.height, s.depth};
  j["mode"] = plan.cylinder ? "cylinder" : "flat";
  if (plan.cylinder) {
    j["cylinder_radius"] = plan.radius;
    j["wrap"] = o.wrap;
    j["blank"] = "cyl:0," + std::to_string(s.width) + "," + std::to_string(plan.radius);
  } else {
    j["blank"] = "box:0," + std::to_string(plan.field.v0) + "," + std::to_string(plan.partBottom) +
                 "," + std::to_string(s.width) + "," + std::to_string(plan.field.vEnd()) + ",0";
  }
  j["grid_mm"] = s.gridSpacing;
  j["stepover_mm"] = s.stepover;
  j["max_curvature_per_mm"] = s.maxCurvature;
  j["finish"] = {
      {"passes", s.finishPasses}, {"dense_points", s.finishDense}, {"points", s.finishPoints}};
  if (!o.roughTool.empty())
    j["rough"] = {
        {"passes", s.roughPasses}, {"dense_points", s.roughDense}, {"points", s.roughPoints}};
  j["timing_s"] = {
      {"load", loadS},
      {"smooth", s.smoothS},
      {"heights", s.heightsS},
      {"spline", s.splineS},
      {"grid", s.fieldS},
      {"rough", s.roughS},
      {"finish", s.finishS},
      {"chord_link", s.chordS},
      {"post", postS},
      {"part", partS},
      {"total", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}};
  j["cycle_time_s"] = o.estimateCycle ? nlohmann::json(cycleS) : nlohmann::json();
  j["output"] = o.outPath;
  if (!o.partOut.empty()) j["part"] = o.partOut;
  return j;
}

}  // namespace voxcam::relief
