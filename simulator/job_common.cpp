#include "simulator/job_common.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "core/errors.h"
#include "core/file_io.h"
#include "core/tool_library.h"
#include "core/units.h"
#include "gcode/cycle_time.h"
#include "gcode/tool_table.h"
#include "simulator/rotary_table.h"

namespace voxcam::simulator {

namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// "T3". Appended piecewise: GCC 12 misfires -Wrestrict / -Wstringop-overflow on
// `"T" + std::to_string(n)` (PR 105329).
std::string toolKey(int n) {
  std::string s = "T";
  s += std::to_string(n);
  return s;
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

}  // namespace

void writeJsonFile(const std::string& path, const nlohmann::json& j) {
  writeFileAtomic(
      path, [&](std::ostream& f) { f << j.dump(2) << "\n"; }, "JSON file");
}

SimulationRun runSimulation(const std::string& gcodePath, const std::string& unitsIn,
                            const std::vector<std::string>& toolArgs, const std::string& blank,
                            double voxel, Backend backend, bool progress,
                            const ProgramSetup& program, const CollisionSetup& collide,
                            bool recordEngagement) {
  if (!(voxel > 0)) throw UsageError("--voxel must be > 0");
  const auto t0 = Clock::now();
  SimulationRun r;

  gcode::InterpreterOptions io;
  if (unitsIn == "inch") {
    io.defaultUnits = gcode::Units::Inch;
  } else if (unitsIn != "mm") {
    throw UsageError("--units-in must be mm or inch");
  }
  r.collisionSetup = collide;
  if (collide.holderClearanceMm && !(*collide.holderClearanceMm >= 0))
    throw UsageError("--holder-clearance must be a number >= 0");
  // Fixtures and the library first: a typo there should not cost the program's interpretation.
  std::vector<std::shared_ptr<const Stock>> fixtures;
  for (const std::string& f : collide.fixtures) {
    try {
      fixtures.push_back(std::make_shared<const Stock>(Stock::fromBlank(f, voxel)));
    } catch (const InputError& e) {
      throw InputError(std::string("fixture '") + f + "': " + e.what());
    }
  }
  r.tFixtures = since(t0);
  std::map<int, Cutter> library;
  if (!collide.toolLibrary.empty()) library = loadToolLibrary(collide.toolLibrary);
  for (const std::string& arg : toolArgs) {
    const auto [number, spec] = splitToolArg(arg);
    Cutter c = [&, number = number, spec = spec] {
      try {
        return Cutter::parse(spec);
      } catch (const InputError& e) {
        if (number < 0) throw;
        throw InputError(toolKey(number) + ": " + e.what());
      }
    }();
    if (number < 0) {
      if (toolArgs.size() > 1)
        throw UsageError("with several --tool options each needs T<number>=TOOL ('" + arg + "')");
      r.tools.emplace(-1, c);
    } else {
      r.tools.emplace(number, c);
    }
  }
  if (!library.empty() && (r.tools.empty() || !r.tools.count(-1)))
    for (const auto& [number, c] : library) r.tools.emplace(number, c);  // --tool wins
  // Cutter compensation (G41/G42 D) offsets by the diameter of the cutter that is simulated.
  for (const auto& [number, c] : r.tools) {
    if (number < 0) io.compDiameter = c.diameter();
    else io.cutterDiameters[number] = c.diameter();
  }
  io.subroutinePath = program.subroutinePath;
  const auto tProgram = Clock::now();
  if (!program.toolTable.empty()) io.toolTable = gcode::readToolTable(program.toolTable);
  gcode::Interpreter interp(io);
  // The moves, and the cycle time of the machine's own axes (tool changes, dwells and the
  // operation headings included), estimated as the program streams, before a C table is folded.
  struct Tee : gcode::MoveSink {
    gcode::MoveCollector moves;
    gcode::CycleTimeEstimator time;
    explicit Tee(const gcode::MachineLimits& l) : time(l) {}
    void onMove(const gcode::Move& m) override {
      moves.onMove(m);
      time.onMove(m);
    }
    void onToolChange(int line, int tool) override { time.onToolChange(line, tool); }
    void onDwell(int line, double s) override { time.onDwell(line, s); }
    void onComment(int line, const std::string& t) override { time.onComment(line, t); }
  } tee(program.machine ? program.machine->limits : gcode::MachineLimits{});
  interp.runFile(gcodePath, tee);
  r.cycleTime = tee.time.finish();
  gcode::MoveCollector& moves = tee.moves;
  if (program.machine) {
    r.machineName = program.machine->name;
    r.travel = gcode::checkTravel(moves.moves, *program.machine, 100, &r.travelCount);
  }
  if (r.tools.empty()) {
    for (const auto& [number, def] : interp.headerTools()) {
      try {
        r.tools.emplace(number, Cutter::parse(def.spec()));
      } catch (const InputError& e) {
        throw InputError(std::string("tool T") + std::to_string(number) +
                             " from the program's header: " + e.what(),
                         gcodePath);
      }
    }
    if (r.tools.empty())
      throw UsageError("no --tool given and the program's header comments name no tool");
  }
  // A C rotary table: the simulation works in the workpiece frame (rotary_table.h). A and B are
  // turned by the removal kernels (SimulationOptions::rotaryAxis).
  const RotaryAxis rotary = programRotaryAxis(moves.moves);
  if (rotary == RotaryAxis::C) {
    double cutterRadius = 0;
    for (const auto& [n, c] : r.tools) cutterRadius = std::max(cutterRadius, c.radius());
    moves.moves = foldRotaryTable(moves.moves, maxRadiusAboutZ(moves.moves) + cutterRadius,
                                  0.05 * voxel);
  }

  r.tProgram = since(tProgram);
  r.blank = blank;
  if (isAutoBlank(blank)) {
    r.autoBlank = resolveAutoBlank(blank, moves.moves, r.tools, interp.headerStock(), gcodePath);
    r.blank = r.autoBlank->spec;
    if (progress) {
      std::string note = "voxcam: blank auto: " + r.blank;
      note += r.autoBlank->source == "header"
                  ? " (the stock in the program's header comments)"
                  : " (cutting extents + " + formatNumber(r.autoBlank->marginMm) +
                        " mm, top where the first cutting move, line " +
                        std::to_string(r.autoBlank->entryLine) + ", starts)";
      std::fprintf(stderr, "%s\n", note.c_str());
    }
  }
  const auto tBlank = Clock::now();
  r.stock = std::make_unique<Stock>(Stock::fromBlank(r.blank, voxel));
  r.tBlank = since(tBlank);
  const double before = r.stock->insideVolume();
  r.tLoad = since(t0);

  // Stick-out from the tool table (G43 H): the length offset is the gauge length from the spindle
  // to the tip, so the stick-out is that minus the holder's height.
  for (auto& [number, c] : r.tools) {
    if (c.assembly().stickoutGiven || c.assembly().holder.empty()) continue;
    for (const gcode::Move& m : moves.moves) {
      if ((number >= 0 && m.tool != number) || !(m.toolLengthOffset > 0)) continue;
      const double s = m.toolLengthOffset - c.assembly().holderHeight();
      const std::string name = number >= 0 ? toolKey(number) : std::string("the tool");
      if (!(s >= c.fluteLength()))
        throw InputError(name + ": the G43 length " + formatNumber(m.toolLengthOffset) +
                             " mm less the holder's " + formatNumber(c.assembly().holderHeight()) +
                             " mm leaves a stick-out shorter than the flutes (" +
                             formatNumber(c.fluteLength()) + " mm)",
                         SourceLocation{gcodePath, m.line, 0});
      c.setShank(c.shankRadius(), s);
      ToolAssembly as = c.assembly();
      as.stickoutGiven = true;
      c.setAssembly(as);
      break;
    }
  }

  const auto t1 = Clock::now();
  SimulationOptions so;
  so.backend = backend;
  so.progress = progress;
  so.collisions = collide.enabled;
  so.rapidDogleg = collide.rapidDogleg || (program.machine && program.machine->rapidDogleg);
  so.fixtures = std::move(fixtures);
  so.rotaryAxis = rotary == RotaryAxis::B ? 1 : 0;
  so.engagement = recordEngagement;
  if (collide.holderClearanceMm)
    so.collisionHorizonMm = std::max(so.collisionHorizonMm, 2 * *collide.holderClearanceMm);
  r.sim = std::make_unique<Simulation>(*r.stock, r.tools, so);
  r.sim->run(std::move(moves.moves));  // the program's moves live on in sim->moves()
  r.sim->finish();
  r.collisions = r.sim->collisions();
  // Moves past the machine's travel limits are collisions of class travel (issue 20's block).
  for (const gcode::TravelEvent& e : r.travel) {
    std::string msg = std::string(1, e.axis) + " " + formatNumber(e.value) + " is past the " +
                      (e.value > e.limit ? "maximum " : "minimum ") + formatNumber(e.limit) +
                      " of the machine's travel";
    r.collisions.addTravel(e.line, toolKey(e.tool), e.at, msg);
  }
  if (r.travelCount > r.travel.size()) r.collisions.counts["travel"] += r.travelCount - r.travel.size();
  r.tSimulate = since(t1);
  r.removedVolume = before - r.stock->insideVolume();
  return r;
}

nlohmann::json simulationMetrics(const SimulationRun& r, double voxel) {
  const gcode::CycleTime& ct = r.cycleTime;
  nlohmann::json findings = nlohmann::json::array();
  for (const Finding& f : r.sim->findings())
    findings.push_back({{"kind", f.kind},
                        {"line", f.line},
                        {"at", {f.at.x(), f.at.y(), f.at.z()}},
                        {"message", f.message}});
  nlohmann::json counts = nlohmann::json::object();
  for (const auto& [k, n] : r.sim->findingCounts()) counts[k] = n;
  nlohmann::json toolsJ = nlohmann::json::object();
  for (const auto& [n, c] : r.tools) toolsJ[n < 0 ? std::string("all") : toolKey(n)] = c.describe();

  nlohmann::json m;
  m["voxel_mm"] = voxel;
  m["backend"] = backendName(r.sim->backend());
  m["moves"] = r.sim->moves().size();
  m["removed_volume_mm3"] = r.removedVolume;
  m["cycle_time_s"] = ct.total_s;
  nlohmann::json perTool = nlohmann::json::object();
  for (const auto& [n, sec] : ct.perTool_s) perTool[toolKey(n)] = sec;
  m["cycle_time"] = {{"total_s", ct.total_s}, {"rapid_s", ct.rapid_s},
                     {"feed_s", ct.feed_s},   {"tool_change_s", ct.toolChange_s},
                     {"dwell_s", ct.dwell_s}, {"per_tool_s", perTool}};
  m["timing_s"] = {{"load", r.tLoad}, {"simulate", r.tSimulate}};
  m["findings"] = findings;
  m["findings_count"] = counts;
  m["tools"] = toolsJ;
  nlohmann::json blank = {{"spec", r.blank},
                          {"source", r.autoBlank ? r.autoBlank->source : std::string("given")}};
  if (r.autoBlank && r.autoBlank->source == "toolpath") {
    blank["margin_mm"] = r.autoBlank->marginMm;
    blank["entry_line"] = r.autoBlank->entryLine;
  }
  m["blank"] = blank;
  nlohmann::json ops = nlohmann::json::array();
  for (const gcode::OperationTime& o : ct.operations)
    ops.push_back({{"name", o.name}, {"tool", toolKey(o.tool)}, {"line", o.line},
                   {"seconds", o.seconds}});
  m["cycle_time"]["per_operation"] = ops;
  if (!r.machineName.empty()) m["machine"] = r.machineName;
  // Moves past the machine's travel limits (the collisions block's `travel` class).
  nlohmann::json travel = nlohmann::json::array();
  for (const gcode::TravelEvent& e : r.travel) {
    const double past = std::abs(e.value - e.limit);
    travel.push_back({{"class", "travel"},
                      {"line", e.line},
                      {"axis", std::string(1, e.axis)},
                      {"value", e.value},
                      {"limit", e.limit},
                      {"past_mm", past},
                      {"at", {e.at.x(), e.at.y(), e.at.z()}}});
  }
  m["travel"] = {{"count", r.travelCount}, {"events", travel}};
  m["collisions"] = r.collisions.toJson();
  // The pose of the first few crash events (3-axis moves): the tip on the move where the tool's
  // axis passes nearest the contact, and the assembly's outline (z, r) from the tip up, so the
  // report can draw the tool there (render/report_job.cpp).
  {
    int drawn = 0;
    auto& evJ = m["collisions"]["events"];
    for (size_t i = 0; i < r.collisions.events.size() && i < evJ.size() && drawn < 3; ++i) {
      const CollisionEvent& e = r.collisions.events[i];
      if (e.cls == "rapid" || e.cls == "travel" || e.move >= r.sim->moves().size()) continue;
      const gcode::Move& mv = r.sim->moves()[e.move];
      if (mv.from[3] != 0.0 || mv.to[3] != 0.0 || mv.fromBC[0] != 0.0 || mv.toBC[0] != 0.0)
        continue;  // a tilted tool: no pose drawn
      int number = -1;
      if (e.tool.size() > 1 && e.tool[0] == 'T') number = std::atoi(e.tool.c_str() + 1);
      auto it = r.tools.find(number);
      if (it == r.tools.end()) it = r.tools.find(-1);
      if (it == r.tools.end()) continue;
      const Cutter& c = it->second;
      const Vec3d a = mv.from.head<3>(), b = mv.to.head<3>();
      const Vec2d ab = (b - a).head<2>();
      // (a vertical move: its lower end, where the tool reaches deepest)
      double t = a.z() < b.z() ? 0.0 : 1.0;
      if (ab.squaredNorm() > 1e-12)
        t = std::clamp((e.at.head<2>() - a.head<2>()).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
      const Vec3d tip = a + t * (b - a);
      nlohmann::json outline = nlohmann::json::array();
      const ToolAssembly& as = c.assembly();
      double z = 0;
      outline.push_back({0.0, c.radius()});
      outline.push_back({c.fluteLength(), c.radius()});
      if (as.neckDiameter > 0 && as.neckLength > c.fluteLength()) {
        outline.push_back({c.fluteLength(), 0.5 * as.neckDiameter});
        outline.push_back({as.neckLength, 0.5 * as.neckDiameter});
      }
      outline.push_back({std::max(c.fluteLength(), as.neckLength), c.shankRadius()});
      outline.push_back({c.stickout(), c.shankRadius()});
      z = c.stickout();
      for (const auto& segs : {as.holder, as.spindle}) {
        for (const RevolvedSegment& sg : segs) {
          outline.push_back({z, 0.5 * sg.d});
          z += sg.h;
          outline.push_back({z, 0.5 * (sg.dTop > 0 ? sg.dTop : sg.d)});
        }
      }
      evJ[i]["pose"] = {{"tip", {tip.x(), tip.y(), tip.z()}}, {"outline", outline}};
      ++drawn;
    }
  }
  if (r.collisionSetup.holderClearanceMm) {
    m["collisions"]["holder_clearance_limit_mm"] = *r.collisionSetup.holderClearanceMm;
    for (const auto& [tool, c] : r.collisions.perTool) {
      if (!c.holder || *c.holder >= *r.collisionSetup.holderClearanceMm) continue;
      m["findings"].push_back(
          {{"kind", "holder_clearance"},
           {"line", c.line},
           {"tool", tool},
           {"message", "the holder of " + tool + " comes within " + formatNumber(*c.holder) +
                           " mm of the stock (--holder-clearance " +
                           formatNumber(*r.collisionSetup.holderClearanceMm) + ")"}});
      m["findings_count"]["holder_clearance"] =
          m["findings_count"].value("holder_clearance", 0) + 1;
    }
  }
  if (!r.collisionSetup.fixtures.empty()) m["fixtures"] = r.collisionSetup.fixtures;
  return m;
}

}  // namespace voxcam::simulator
