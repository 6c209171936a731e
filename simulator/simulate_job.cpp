#include "simulator/simulate_job.h"

#include <filesystem>

#include "core/errors.h"
#include "core/file_io.h"
#include "simulator/engagement.h"
#include "simulator/job_common.h"
#include "simulator/stock_io.h"

namespace voxcam::simulator {

// Program, tools, stock and cut live in job_common.cpp (shared with `voxcam verify`).
nlohmann::json runSimulateJob(const SimulateJobOptions& o) {
  if (!(o.voxel > 0)) throw UsageError("--voxel must be > 0");
  if (o.outDir.empty()) throw UsageError("--out is required");
  checkOutputDirPath(o.outDir, "--out");  // before the simulation, not after it
  const bool eng = o.engagement || !o.engagementPath.empty();
  EngagementParams ep;
  if (eng) {
    if (!o.engagementPath.empty()) checkOutputFilePath(o.engagementPath, "--engagement");
    if (o.flutes < 0) throw UsageError("--flutes must be > 0");
    if (o.spindleRpm < 0) throw UsageError("--spindle must be > 0");
    ep.flutes = o.flutes;
    ep.spindleRpm = o.spindleRpm;
    if (!o.material.empty()) ep.material = loadMaterial(o.material);
  }
  const SimulationRun run = runSimulation(o.gcodePath, o.unitsIn, o.tools, o.blank, o.voxel,
                                          o.backend, o.progress, o.program, o.collide, eng);
  const Stock& stock = *run.stock;

  ensureOutputDir(o.outDir, "--out folder");
  const std::string dir = o.outDir + "/";
  saveStock(stock, dir + "stock.vxs");
  size_t triangles = 0;
  if (o.writeStl) triangles = exportStl(stock, dir + "stock.stl");
  if (o.writePly) triangles = exportPly(stock, dir + "stock.ply");

  nlohmann::json m = simulationMetrics(run, o.voxel);
  m["stock"] = {{"file", "stock.vxs"},
                {"surface", o.writeStl ? "stock.stl" : (o.writePly ? "stock.ply" : "")},
                {"triangles", triangles},
                {"allocated_bricks", stock.allocatedBricks()},
                {"memory_bytes", stock.memoryBytes()},
                {"primitives", run.sim->primitives()}};
  if (eng) {
    const std::vector<MoveEngagement> e = computeEngagement(*run.sim, ep);
    m["engagement"] = {
        {"per_tool", engagementSummary(run.sim->moves(), e, ep.material.has_value())}};
    if (ep.material) m["engagement"]["material"] = ep.material->name;
    if (!o.engagementPath.empty()) {
      writeEngagementLines(o.engagementPath, run.sim->moves(), e, ep.material.has_value());
      m["engagement"]["file"] = o.engagementPath;
    }
  }
  writeJsonFile(dir + "metrics.json", m);
  return m;
}

}  // namespace voxcam::simulator
