#include "tools/cli/run_job.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "core/errors.h"
#include "core/file_io.h"
#include "core/mesh.h"
#include "core/progress.h"
#include "gcode/post.h"
#include "planner/plan_job.h"
#include "planner/relief/relief_job.h"
#include "simulator/job_common.h"
#include "simulator/verify_job.h"
#include "tools/cli/render_api.h"
#include "tools/scene/scene_parts.h"

namespace fs = std::filesystem;

namespace voxcam::scene {

namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

planner::Milling parseMilling(const std::string& m) {
  if (m == "climb") return planner::Milling::Climb;
  if (m == "conventional") return planner::Milling::Conventional;
  return planner::Milling::Zigzag;
}

// Wall seconds of the plan's steps over all its operations (metrics timing_s.plan_steps).
struct PlanTimes {
  double part = 0;  // the part generated (and written) or read for the planner
  double voxelize = 0, raycast = 0, roughing = 0, finishRaster = 0, contours = 0, meshDrop = 0;
  double linking = 0, post = 0;
  double contourDrop = 0;  // part of contours: inside MeshDrop::dropMany

  nlohmann::json toJson() const {
    return {{"part", part},
            {"voxelize", voxelize},
            {"raycast", raycast},
            {"roughing", roughing},
            {"finish_raster", finishRaster},
            {"contours", contours},
            {"contours_mesh_drop", contourDrop},
            {"mesh_drop", meshDrop},
            {"linking", linking},
            {"post", post}};
  }
};

bool sayProgress(const RunOptions& o) {
  return o.progress && progressMode() != ProgressMode::Quiet;
}

// Plans the rough/finish operations on `part`; writes the program to gcodePath.
void planScene(const Scene& s, const Mesh& part, Backend backend, const std::string& gcodePath,
               bool progress, PlanTimes& times) {
  gcode::Toolpath all;
  const Operation* rough = nullptr;
  bool first = true;
  for (const Operation& op : s.operations) {
    if (op.type == "rough") {
      rough = &op;
      continue;
    }
    planner::PlanOptions po;
    po.voxel = s.planVoxel;
    // Rays at half the voxel, two CL lattice points per ray cell: the same CL lattice as the
    // planner's default (voxel / 4) with a quarter of the between-ray error.
    po.raySpacing = s.raySpacing > 0 ? s.raySpacing : s.planVoxel / 2;
    po.sub = std::max(1, int(std::lround(s.planVoxel / (4 * po.raySpacing))));
    po.finishTool = s.tools.at(op.tool);
    po.stepover = op.stepover;
    po.scallop = op.scallop;
    po.angleDeg = op.angleDeg;
    po.milling = parseMilling(op.milling);
    po.strategy = planner::parseFinishStrategy(op.strategy, "operations.strategy");
    po.steepAngleDeg = op.steepAngleDeg;
    po.contourStep = op.contourStep;
    po.blank = s.blank;
    po.safeZ = s.machine.safeZ;
    po.feed = s.machine.feed;
    po.plungeFeed = s.machine.plungeFeed;
    po.spindle = s.machine.spindle;
    po.backend = backend;
    po.post = planner::parsePostDialect(s.machine.post);
    if (first && rough) {
      po.roughTool = s.tools.at(rough->tool);
      po.stepdown = rough->stepdown;
      po.roughStepover = rough->stepover;
      po.allowance = rough->allowance;
    }
    po.progress = progress;
    planner::PlanResult r = planner::planMesh(part, po);
    const planner::PlanStats& st = r.stats;
    times.voxelize += st.voxelizeS;
    times.raycast += st.raycastS;
    times.roughing += st.roughS;
    times.finishRaster += st.rasterS;
    times.contours += st.contourS;
    times.contourDrop += st.contourDropS;
    times.meshDrop += st.meshDropS + st.meshBuildS;
    times.linking += st.linkS;
    // Tool numbers as the scene names them (the planner counts 1, 2, ...).
    for (auto& o : r.toolpath.operations) o.tool = o.name == "rough" ? rough->toolNumber : op.toolNumber;
    if (first) {
      all.safeZ = r.toolpath.safeZ;
    } else {
      all.safeZ = std::max(all.safeZ, r.toolpath.safeZ);
    }
    for (auto& o : r.toolpath.operations) all.operations.push_back(std::move(o));
    first = false;
  }
  all.name = s.name;
  gcode::PostOptions post;
  post.dialect = planner::parsePostDialect(s.machine.post);
  post.programName = s.name;
  const auto t = Clock::now();
  gcode::writeProgramFile(all, post, gcodePath);
  times.post = since(t);
  if (progress && progressMode() != ProgressMode::Quiet)
    std::fprintf(stderr, "voxcam: plan %-19s %8.3f s\n", "post", times.post);
}

void sayStep(const RunOptions& o, const std::string& stage, const std::string& step, double sec) {
  if (sayProgress(o))
    std::fprintf(stderr, "voxcam: %-24s %8.3f s\n", (stage + " " + step).c_str(), sec);
}

}  // namespace

RunResult runScene(const Scene& s, const RunOptions& opts) {
  RunResult res;
  res.outDir = opts.outDir.empty() ? (fs::path("out") / s.name).string() : opts.outDir;
  ensureOutputDir(res.outDir, "--out folder");
  const Backend backend = parseBackend(opts.backend.empty() ? s.backend : opts.backend);
  const auto t0 = Clock::now();

  // 1. The part.
  std::string partPath;
  PlanTimes planTimes;
  const std::string partOut = (fs::path(res.outDir) / "part.stl").string();
  if (s.part.kind == PartSource::MeshFile) {
    partPath = s.part.mesh;
  } else if (s.part.kind == PartSource::Generated) {
    saveStl(generatePart(s.part.generator, std::min(0.25, s.planVoxel)), partOut);
    partPath = partOut;
  } else {
    partPath = partOut;  // written by the relief job below
  }
  // The mesh the planner and the verification both use, read once (the file as written: a
  // generated part's STL holds float vertices).
  std::shared_ptr<const Mesh> partMesh;

  // 2. The program.
  std::vector<std::string> tools;
  for (const auto& [key, spec] : s.tools) tools.push_back(key + "=" + spec);
  std::string unitsIn = "mm";
  if (!s.gcode.empty()) {
    res.gcodePath = s.gcode;
    unitsIn = s.unitsIn;
  } else {
    res.gcodePath = (fs::path(res.outDir) / (s.name + ".ngc")).string();
    const Operation& first = s.operations.front();
    if (first.type == "relief") {
      relief::ReliefJobOptions r = first.relief;
      r.tool = s.tools.at(first.tool);
      r.outPath = res.gcodePath;
      r.partOut = partOut;
      r.post = s.machine.post;
      r.feed = s.machine.feed;
      r.plungeFeed = s.machine.plungeFeed;
      r.rpm = s.machine.spindle;
      if (!std::isnan(s.machine.safeZ)) r.safeZ = s.machine.safeZ;
      r.progress = opts.progress;
      r.estimateCycle = false;  // the summary is discarded (the simulator times the program)
      (void)relief::runReliefJob(r);
      // The relief job numbers its tools itself: a single tool serves every tool number.
      tools = {s.tools.at(first.tool)};
      if (!r.roughTool.empty()) tools = {"T1=" + r.roughTool, "T2=" + r.tool};
    } else {
      partMesh = std::make_shared<const Mesh>(loadMesh(partPath));
      planTimes.part = since(t0);
      sayStep(opts, "plan", "part", planTimes.part);
      planScene(s, *partMesh, backend, res.gcodePath, opts.progress, planTimes);
    }
  }
  const double planS = since(t0);

  // 3. Verify.
  simulator::VerifyJobOptions vo;
  vo.gcodePath = res.gcodePath;
  vo.partPath = partPath;
  vo.partMesh = partMesh;
  vo.blank = s.blank;
  vo.outDir = res.outDir;
  vo.tools = tools;
  vo.voxel = s.voxel;
  vo.unitsIn = unitsIn;
  vo.program.subroutinePath = s.subroutinePath;
  vo.program.machine = s.machine.profile;
  vo.spec = s.acceptance;
  vo.collide.fixtures = s.fixtures;
  vo.collide.rapidDogleg = s.rapidDogleg;
  vo.backend = backend;
  // Auto: the measurement on the host, where it is faster in every bundled scene (issue 24: on
  // an H100 host 0.11-0.42 s on its CPU against 0.52-1.13 s on the device, which downloads the
  // cut stock and uploads it again with the part's BVH); the simulation stays on the device.
  if (backend == Backend::Auto && cudaAvailable()) {
    vo.measureBackend = Backend::Cpu;
    if (sayProgress(opts))
      std::fprintf(stderr,
                   "voxcam: backend auto: measuring on the CPU (faster there; "
                   "--backend cuda measures on the device)\n");
  }
  vo.progress = opts.progress;
  simulator::VerifyResult vr = simulator::runVerifyJob(vo);
  res.metrics = vr.metrics;
  res.pass = vr.pass;
  res.metrics["scene"] = {{"name", s.name}, {"file", s.path}, {"description", s.description}};
  res.metrics["timing_s"]["plan"] = planS;
  // The plan's steps (relief scenes and given programs: the relief job's or no steps).
  if (partMesh) res.metrics["timing_s"]["plan_steps"] = planTimes.toJson();
  {
    const nlohmann::json& t = res.metrics["timing_s"];
    // In the order run (the JSON objects sort their keys).
    for (const char* step : {"part_read", "mesh_check", "fixtures", "program", "blank"})
      if (t.contains("load_steps")) sayStep(opts, "load", step, t["load_steps"].value(step, 0.0));
    sayStep(opts, "simulate", "cut", t.value("simulate", 0.0));
    for (const char* step : {"setup", "samples"})
      if (t.contains("measure_steps"))
        sayStep(opts, "measure", step, t["measure_steps"].value(step, 0.0));
  }
  simulator::writeJsonFile((fs::path(res.outDir) / "metrics.json").string(), res.metrics);

  // 4. Images and report.
  if (opts.render && s.render) {
    const auto t = Clock::now();
    render::ReportJobOptions ro;
    ro.dir = res.outDir;
    ro.views = s.views;
    ro.width = s.width;
    ro.height = s.height;
    ro.progress = opts.progress;
    ro.updateMetricsTiming = false;  // written once below, with the scene block
    const auto files = cli::renderApi().runReportJob(ro);
    if (!files.empty()) res.reportPath = files.back();
    res.metrics["timing_s"]["render"] = since(t);
    simulator::writeJsonFile((fs::path(res.outDir) / "metrics.json").string(), res.metrics);
  }
  return res;
}

}  // namespace voxcam::scene
