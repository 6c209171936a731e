#pragma once
// Pieces shared by the simulate and verify jobs (simulate_job.h, verify_job.h): interpret the
// program, resolve the tools (--tool arguments or the program's header comments), build the stock
// from BLANK, cut, and the simulate part of metrics.json.
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/cutter.h"
#include "core/parallel.h"
#include "gcode/cycle_time.h"
#include "gcode/interpreter.h"
#include "gcode/machine_profile.h"
#include "gcode/move.h"
#include "simulator/auto_blank.h"
#include "simulator/simulation.h"
#include "simulator/stock.h"

namespace voxcam::simulator {

// What the program runs on besides the tools (issue 21): where its subroutine files are and the
// machine (cycle-time limits, rapids, travel).
struct ProgramSetup {
  std::vector<std::string> subroutinePath;  // --subroutine-path
  std::optional<gcode::MachineProfile> machine;  // --machine / a scene's `machine`
  std::string toolTable;  // --tool-table: LinuxCNC tool.tbl (G43 H lengths, G41 D diameters)
};

// The collision options of simulate / verify / run (issue 20, collision.h).
struct CollisionSetup {
  std::vector<std::string> fixtures;        // FIX: "box:x0,y0,z0,x1,y1,z1" or a mesh path, each
  std::string toolLibrary;                  // --tool-library (core/tool_library.h); "" none
  std::optional<double> holderClearanceMm;  // --holder-clearance: a finding below it
  bool rapidDogleg = false;                 // the machine's rapids: Z up, XY, Z down
  bool enabled = true;
};

struct SimulationRun {
  std::map<int, Cutter> tools;   // -1: one tool for every number
  std::unique_ptr<Stock> stock;  // stable address: sim refers to it
  std::unique_ptr<Simulation> sim;
  double tLoad = 0, tSimulate = 0;
  // Parts of tLoad (metrics timing_s.load_steps): fixtures' stocks, the program interpreted
  // (cycle time, travel and a C table's fold included), the blank's stock voxelized.
  double tFixtures = 0, tProgram = 0, tBlank = 0;
  double removedVolume = 0;
  std::string blank;                   // the BLANK the stock was built from (auto resolved)
  std::optional<AutoBlank> autoBlank;  // set for --blank auto[:MARGIN] (auto_blank.h)
  gcode::CycleTime cycleTime;          // of the program's own moves (a C table not folded in)
  std::string machineName;             // the profile's name ("" none)
  std::vector<gcode::TravelEvent> travel;  // moves past the machine's travel limits
  size_t travelCount = 0;
  // After the cut (collision.h). Machine-limit (travel) events of a machine profile go in with
  // collisions.addTravel(...) before simulationMetrics / the verify checks read it.
  Collisions collisions;
  CollisionSetup collisionSetup;
};

// Interprets gcodePath (unitsIn "mm" | "inch"), resolves `toolArgs` ("ball:6" or "T1=ball:6";
// empty: the program's header), builds the stock from `blank` at `voxel` ("auto[:MARGIN]":
// auto_blank.h; a one-line notice says what it chose unless `progress` is off) and cuts it.
// Cutter compensation in the program uses the resolved tools' diameters; `program` gives the
// subroutine folders and the machine: its limits time the cycle (per tool and per operation),
// its travel limits are checked on every move.
// Throws InputError, UsageError, ResourceError.
// `collide` adds fixtures, a tool library (its tools by number, --tool wins), the clearance limit
// and the dogleg rapids. `recordEngagement` keeps each move's engagement (engagement.h; CPU
// removal). Tools without a stick-out but with a holder take it from the program's
// G43 H length offset (tool table length − holder height) when the program sets one.
SimulationRun runSimulation(const std::string& gcodePath, const std::string& unitsIn,
                            const std::vector<std::string>& toolArgs, const std::string& blank,
                            double voxel, Backend backend, bool progress,
                            const ProgramSetup& program = {}, const CollisionSetup& collide = {},
                            bool recordEngagement = false);

// metrics.json keys of `voxcam simulate` that do not depend on written files: voxel_mm, backend,
// moves, removed_volume_mm3, cycle_time_s, cycle_time, timing_s{load, simulate}, findings,
// findings_count, tools, blank {spec, source: given | header | toolpath, margin_mm, entry_line},
// collisions (INTERFACES.md; always, count 0 included; a finding "holder_clearance" per tool whose
// holder came closer than --holder-clearance).
nlohmann::json simulationMetrics(const SimulationRun& run, double voxel);

// Writes j (indented) through a temporary name renamed on success.
void writeJsonFile(const std::string& path, const nlohmann::json& j);

}  // namespace voxcam::simulator
