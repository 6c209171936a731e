#include "simulator/verify_job.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "core/blank_spec.h"
#include "core/errors.h"
#include "core/file_io.h"
#include "core/mesh.h"
#include "core/mesh_check.h"
#include "core/surface_solid.h"
#include "simulator/acceptance.h"
#include "simulator/job_common.h"
#include "simulator/measure.h"
#include "simulator/stock_io.h"

namespace voxcam::simulator {

namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string absPath(const std::string& p) {
  std::error_code ec;
  const auto a = std::filesystem::absolute(p, ec);
  return ec ? p : a.lexically_normal().string();
}

nlohmann::json vec(const Vec3d& v) { return {v.x(), v.y(), v.z()}; }

// deviation.bin (verify_job.h): "VXDEV1\0\0", u64 count, then per sample 7 × f32 + i32 line.
void writeDeviationBin(const std::string& path, const Measurement& m,
                       const gcode::MoveList& moves) {
  writeFileAtomic(
      path,
      [&](std::ostream& f) {
        const char magic[8] = {'V', 'X', 'D', 'E', 'V', '1', 0, 0};
        f.write(magic, 8);
        const uint64_t n = m.samples.size();
        f.write(reinterpret_cast<const char*>(&n),
                8);  // little endian hosts only (x86-64, aarch64)
        std::vector<char> buf;
        buf.reserve(32 * 4096);
        for (size_t i = 0; i < m.samples.size(); ++i) {
          const SurfaceSample& s = m.samples[i];
          const float v[7] = {float(s.p.x()), float(s.p.y()), float(s.p.z()),    float(s.n.x()),
                              float(s.n.y()), float(s.n.z()), float(s.deviation)};
          const int32_t line = s.move != kNoMove && s.move < moves.size() ? moves[s.move].line : 0;
          const size_t at = buf.size();
          buf.resize(at + 32);
          std::memcpy(buf.data() + at, v, 28);
          std::memcpy(buf.data() + at + 28, &line, 4);
          if (buf.size() >= 32 * 4096 || i + 1 == m.samples.size()) {
            f.write(buf.data(), std::streamsize(buf.size()));
            buf.clear();
          }
        }
      },
      "deviation file");
}

}  // namespace

// The part as the measurement needs it: a closed outward-oriented solid. An open surface
// single-valued in Z (--part-surface, or detected) becomes the solid below it, its bottom on the
// blank's bottom (or 1 mm below the surface where the blank is not a box) so those faces coincide
// with the blank and measure zero.
struct PartLoad {
  Mesh solid;
  bool surface = false;
  double readS = 0, checkS = 0;  // wall seconds: the mesh read, its check
};

PartLoad loadPart(const VerifyJobOptions& o) {
  PartLoad r;
  const auto t0 = Clock::now();
  Mesh m = o.partMesh ? *o.partMesh : loadMesh(o.partPath);
  r.readS = since(t0);
  const auto t1 = Clock::now();
  MeshCheckOptions co;
  co.selfIntersections = false;
  const bool closed = checkMesh(m, co).closed();
  r.checkS = since(t1);
  if (closed && !o.partSurface) {
    if (!(m.volume() > 0))
      throw InputError("part mesh is not a closed outward-oriented solid (volume <= 0)",
                       o.partPath);
    r.solid = std::move(m);
    return r;
  }
  std::string why;
  if (!isHeightFieldSurface(m, &why)) {
    if (o.partSurface)
      throw InputError("--part-surface: the mesh is not an open surface single-valued in Z: " + why,
                       o.partPath);
    throw InputError(
        "part mesh is not a closed outward-oriented solid (it is open, and not a "
        "surface single-valued in Z that --part-surface could take: " +
            why + ")",
        o.partPath);
  }
  if (!o.partSurface && o.progress)
    std::fprintf(stderr,
                 "voxcam: the part is an open surface single-valued in Z: measured as the solid "
                 "below it (--part-surface says so)\n");
  r.solid = solidBelowSurfaceOnBlank(m, o.blank, o.partPath);
  r.surface = true;
  return r;
}

VerifyResult runVerifyJob(const VerifyJobOptions& o) {
  if (!(o.voxel > 0)) throw UsageError("--voxel must be > 0");
  if (o.outDir.empty()) throw UsageError("--out is required");
  if (o.partPath.empty()) throw UsageError("--part is required");
  checkOutputDirPath(o.outDir, "--out");  // before the simulation, not after it
  const auto t0 = Clock::now();

  // The spec first: a typo there should not cost a simulation.
  AcceptanceSpec spec;
  if (o.spec) {
    spec = parseSpec(*o.spec, "spec");
  } else if (!o.specPath.empty()) {
    spec = loadSpec(o.specPath);
  }
  if (!isAutoBlank(o.blank)) BlankSpec::parse(o.blank);  // a typo fails before the simulation
  const PartLoad pl = loadPart(o);
  const Mesh& part = pl.solid;
  const double tPart = since(t0);

  SimulationRun run =
      runSimulation(o.gcodePath, o.unitsIn, o.tools, o.blank, o.voxel, o.backend, o.progress,
                    o.program, o.collide);

  const auto t1 = Clock::now();
  MeasureOptions mo;
  mo.scallopLimit = spec.maxScallopMm;
  mo.progress = o.progress;
  mo.backend = o.measureBackend.value_or(o.backend);
  std::map<int, Cutter> tools = run.tools;
  const BlankSpec blank = BlankSpec::parse(run.blank);
  const Measurer measurer(*run.stock, run.sim->moves(), tools, blankSdf(blank), part, mo);
  const double tMeasureSetup = since(t1);
  const Measurement ms = measurer.run();
  const double tMeasure = since(t1);

  CheckInputs ci;
  ci.gougeMax = ms.gougeMax;
  ci.scallopMax = ms.scallop.max;
  ci.residualMax = ms.residual.max;
  ci.residualMaxFinished = ms.scallop.max;
  ci.uncutMax = ms.uncutMax;
  ci.uncutArea = ms.uncutArea;
  for (const char* k : {"holder", "spindle", "shank", "neck", "rapid", "fixture", "travel"}) {
    const auto it = run.collisions.counts.find(k);
    ci.collisions[k] = it == run.collisions.counts.end() ? 0 : it->second;
  }
  for (const auto& [tool, c] : run.collisions.perTool)
    if (c.holder && (!ci.holderClearance || *c.holder < *ci.holderClearance))
      ci.holderClearance = *c.holder;
  // --holder-clearance is the spec's min_holder_clearance_mm unless the spec sets it.
  if (!spec.minHolderClearanceMm && o.collide.holderClearanceMm)
    spec.minHolderClearanceMm = o.collide.holderClearanceMm;
  const std::vector<Check> checks = runChecks(spec, ci);
  const bool pass = verdict(checks);

  nlohmann::json m = simulationMetrics(run, o.voxel);
  const gcode::MoveList& moves = run.sim->moves();
  nlohmann::json worst = nlohmann::json::array();
  for (size_t r = 0; r < ms.gouges.size() && r < 10; ++r) {
    const GougeRegion& g = ms.gouges[r];
    nlohmann::json e = {{"depth_mm", g.depth}, {"at", vec(g.at)},        {"lines", g.lines},
                        {"area_mm2", g.area},  {"volume_mm3", g.volume}, {"normal", vec(g.normal)}};
    if (g.exactDepth >= 0) {
      e["exact_depth_mm"] = g.exactDepth;
      e["confirmed"] = g.confirmed;
    }
    worst.push_back(e);
  }
  m["gouge"] = {{"max_depth_mm", ms.gougeMax},
                {"volume_mm3", ms.gougeVolume},
                {"count", ms.gouges.size()},
                {"refuted", ms.refutedGouges},
                {"worst", worst}};
  m["residual"] = {{"max_mm", ms.residual.max},
                   {"mean_mm", ms.residual.mean},
                   {"p95_mm", ms.residual.p95},
                   {"volume_mm3", ms.residualVolume},
                   {"at", vec(ms.residualPeakAt)}};
  m["scallop"] = {{"max_mm", ms.scallop.max},
                  {"mean_mm", ms.scallop.mean},
                  {"p95_mm", ms.scallop.p95},
                  {"at", vec(ms.scallopPeakAt)}};
  m["uncut"] = {{"area_mm2", ms.uncutArea}, {"max_mm", ms.uncutMax}};
  m["timing_s"]["load"] = m["timing_s"]["load"].get<double>() + tPart;
  m["timing_s"]["measure"] = tMeasure;
  m["timing_s"]["load_steps"] = {{"part_read", pl.readS},
                                 {"mesh_check", pl.checkS},
                                 {"fixtures", run.tFixtures},
                                 {"program", run.tProgram},
                                 {"blank", run.tBlank}};
  m["timing_s"]["measure_steps"] = {{"setup", tMeasureSetup},
                                    {"samples", tMeasure - tMeasureSetup}};
  m["timing_s"]["render"] = 0.0;
  m["verdict"] = pass ? "pass" : "fail";
  m["checks"] = checksJson(checks);
  m["spec"] = specJson(spec);
  m["uncertainty_mm"] = ms.uncertainty;
  m["deviation_histogram"] = {
      {"min_mm", ms.histMin}, {"bin_mm", ms.histBin}, {"counts", ms.histCounts}};
  m["measure"] = {{"backend", backendName(ms.backend)},
                  {"samples", ms.samples.size()},
                  {"sample_spacing_mm", ms.spacing},
                  {"part_area_mm2", ms.partArea},
                  {"refined_evaluations", ms.refinedEvaluations},
                  {"inexact_samples", ms.inexactSamples}};
  m["inputs"] = {{"gcode", absPath(o.gcodePath)},
                 {"part", absPath(o.partPath)},
                 {"part_surface", pl.surface},
                 {"blank", run.blank},
                 {"tools", o.tools},
                 {"units_in", o.unitsIn}};
  m["stock"] = {{"file", "stock.vxs"},
                {"allocated_bricks", run.stock->allocatedBricks()},
                {"memory_bytes", run.stock->memoryBytes()},
                {"primitives", run.sim->primitives()}};
  m["deviation_file"] = "deviation.bin";

  ensureOutputDir(o.outDir, "--out folder");
  const std::string dir = o.outDir + "/";
  saveStock(*run.stock, dir + "stock.vxs");
  writeDeviationBin(dir + "deviation.bin", ms, moves);
  writeJunit(dir + "junit.xml", checks, since(t0));
  writeJsonFile(dir + "metrics.json", m);
  VerifyResult res;
  res.metrics = std::move(m);
  res.pass = pass;
  return res;
}

}  // namespace voxcam::simulator
