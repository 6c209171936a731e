#include "simulator/simulate_job.h"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>

#include "core/cutter.h"
#include "core/errors.h"
#include "gcode/cycle_time.h"
#include "gcode/interpreter.h"
#include "simulator/simulation.h"
#include "simulator/stock.h"
#include "simulator/stock_io.h"

namespace voxcam::simulator {

namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// "T3=ball:6" -> (3, "ball:6"); "ball:6" -> (-1, "ball:6").
std::pair<int, std::string> splitToolArg(const std::string& arg) {
  const size_t eq = arg.find('=');
  if (eq == std::string::npos || (arg[0] != 'T' && arg[0] != 't')) return {-1, arg};
  try {
    size_t used = 0;
    const int n = std::stoi(arg.substr(1, eq - 1), &used);
    if (used != eq - 1 || n < 0) throw std::invalid_argument("bad");
    return {n, arg.substr(eq + 1)};
  } catch (const std::exception&) {
    throw UsageError("--tool '" + arg + "': expected T<number>=TOOL");
  }
}

void writeJson(const std::string& path, const nlohmann::json& j) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::trunc);
    if (!f) throw InputError("cannot write", path);
    f << j.dump(2) << "\n";
    if (!f) throw ResourceError("cannot write " + path);
  }
  std::filesystem::rename(tmp, path);
}

}  // namespace

nlohmann::json runSimulateJob(const SimulateJobOptions& o) {
  if (!(o.voxel > 0)) throw UsageError("--voxel must be > 0");
  if (o.outDir.empty()) throw UsageError("--out is required");
  const auto t0 = Clock::now();

  gcode::InterpreterOptions io;
  if (o.unitsIn == "inch") {
    io.defaultUnits = gcode::Units::Inch;
  } else if (o.unitsIn != "mm") {
    throw UsageError("--units-in must be mm or inch");
  }
  gcode::Interpreter interp(io);
  gcode::MoveCollector moves;
  interp.runFile(o.gcodePath, moves);

  std::map<int, Cutter> tools;
  for (const std::string& arg : o.tools) {
    const auto [number, spec] = splitToolArg(arg);
    Cutter c = Cutter::parse(spec);
    if (number < 0) {
      if (o.tools.size() > 1)
        throw UsageError("with several --tool options each needs T<number>=TOOL ('" + arg + "')");
      tools.emplace(-1, c);
    } else {
      tools.emplace(number, c);
    }
  }
  if (tools.empty()) {
    for (const auto& [number, def] : interp.headerTools()) {
      try {
        tools.emplace(number, Cutter::parse(def.spec()));
      } catch (const InputError& e) {
        throw InputError(std::string("tool T") + std::to_string(number) +
                             " from the program's header: " + e.what(),
                         o.gcodePath);
      }
    }
    if (tools.empty())
      throw UsageError("no --tool given and the program's header comments name no tool");
  }

  Stock stock = Stock::fromBlank(o.blank, o.voxel);
  const double before = stock.insideVolume();
  const double tLoad = since(t0);

  const auto t1 = Clock::now();
  SimulationOptions so;
  so.backend = o.backend;
  so.progress = o.progress;
  Simulation sim(stock, tools, so);
  sim.run(moves.moves);
  sim.finish();
  const double tSim = since(t1);
  const double removed = before - stock.insideVolume();

  const gcode::CycleTime ct = gcode::estimateCycleTime(moves.moves);

  std::filesystem::create_directories(o.outDir);
  const std::string dir = o.outDir + "/";
  saveStock(stock, dir + "stock.vxs");
  size_t triangles = 0;
  if (o.writeStl) triangles = exportStl(stock, dir + "stock.stl");
  if (o.writePly) triangles = exportPly(stock, dir + "stock.ply");

  nlohmann::json findings = nlohmann::json::array();
  for (const Finding& f : sim.findings())
    findings.push_back({{"kind", f.kind},
                        {"line", f.line},
                        {"at", {f.at.x(), f.at.y(), f.at.z()}},
                        {"message", f.message}});
  nlohmann::json counts = nlohmann::json::object();
  for (const auto& [k, n] : sim.findingCounts()) counts[k] = n;
  nlohmann::json toolsJ = nlohmann::json::object();
  for (const auto& [n, c] : tools) toolsJ[n < 0 ? std::string("all") : "T" + std::to_string(n)] = c.describe();

  nlohmann::json m;
  m["voxel_mm"] = o.voxel;
  m["backend"] = backendName(sim.backend());
  m["moves"] = moves.moves.size();
  m["removed_volume_mm3"] = removed;
  m["cycle_time_s"] = ct.total_s;
  nlohmann::json perTool = nlohmann::json::object();
  for (const auto& [n, sec] : ct.perTool_s) perTool["T" + std::to_string(n)] = sec;
  m["cycle_time"] = {{"total_s", ct.total_s}, {"rapid_s", ct.rapid_s}, {"feed_s", ct.feed_s},
                     {"tool_change_s", ct.toolChange_s}, {"dwell_s", ct.dwell_s},
                     {"per_tool_s", perTool}};
  m["timing_s"] = {{"load", tLoad}, {"simulate", tSim}};
  m["findings"] = findings;
  m["findings_count"] = counts;
  m["tools"] = toolsJ;
  m["stock"] = {{"file", "stock.vxs"},
                {"surface", o.writeStl ? "stock.stl" : (o.writePly ? "stock.ply" : "")},
                {"triangles", triangles},
                {"allocated_bricks", stock.allocatedBricks()},
                {"memory_bytes", stock.memoryBytes()},
                {"primitives", sim.primitives()}};
  writeJson(dir + "metrics.json", m);
  return m;
}

}  // namespace voxcam::simulator
