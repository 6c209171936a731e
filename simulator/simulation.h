#pragma once
// Simulation: replays a Move stream on a Stock with the whole tool body of each move's cutter,
// records which move last cut every voxel (Stock attribution) and the safety findings.
//
// Start state (gcode/interpreter.h): the first motion of a program carries Move::fromUnknown —
// its `from` is only the assumed machine start, so no material is removed along it and it raises
// no finding (the tool is known only from its end on; real programs start with a retract).
// With several tools, moves before the first tool change (T0, nothing in the spindle) cut nothing;
// a single tool serves every tool number.
// Findings, each with the move's source line:
//   * "rapid_in_stock": a rapid whose tool body removed at least 1/8 voxel of material;
//   * "shank_contact": the shank (above the flute length) removed material the flutes did not;
//   * "plunge_non_centre_cutting": a feed move descending more steeply than 45° with a tool that
//     is not centre cutting, removing material.
//
// Collisions (issue 20, collision.h): when a primitive's checked parts (shank, neck, holder,
// spindle; every part against fixtures) come within the horizon of the material box or of a
// fixture, the primitive joins a "checked group" (up to collisionGroup primitives in a row; the
// batch before it is cut first). A group is cut with the flutes alone, checked against the stock
// as it is then (holder and spindle: any contact; shank and neck: material the flutes did not
// remove) and against the fixtures, then cut with the whole tool body (today's shank cut and
// finding). Within a group a primitive sees the flutes' cut of the whole group: material the
// group's later primitives remove is not seen by its earlier ones (never a false collision; a
// contact missed only where later flutes of the same group cut exactly what the holder touched).
// Primitives far from any material cost one box test. Rapids move along their real path: straight
// (LinuxCNC), or with rapidDogleg Z up first, then XY (and A), then Z down.
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/cutter.h"
#include "core/parallel.h"
#include "gcode/move.h"
#include "simulator/collision.h"
#include "simulator/removal.h"
#include "simulator/stock.h"

namespace voxcam::simulator {

struct Finding {
  std::string kind;  // see above
  int line = 0;      // source line of the move
  uint32_t move = 0; // index into Simulation::moves()
  Vec3d at = Vec3d::Zero();  // a point of the stock where it happened (mm)
  std::string message;
};

struct SimulationOptions {
  Backend backend = Backend::Auto;
  size_t batchPrimitives = 0;      // primitives applied per backend call; 0: the backend's
                                   // choice (RemovalBackend::preferredBatch)
  bool progress = true;            // core/progress.h on long runs
  size_t maxFindings = 1000;       // per kind; more are counted, not listed
  bool collisions = true;          // the checks of collision.h (false: today's findings only)
  double collisionHorizonMm = 3;   // clearance and needed stick-out are measured within this
  size_t collisionGroup = 64;      // primitives per checked group (see above)
  bool rapidDogleg = false;        // rapids: Z up first, then XY, then Z down (machine profile)
  // The program's rotary axis (rotary_table.h programRotaryAxis): 0 for A (about X) and for
  // 3-axis programs, 1 for B (about Y). A move turning the other one is an InputError.
  uint32_t rotaryAxis = 0;
  // Record each move's engagement while cutting (issue 25, engagement.h): CPU removal only; with
  // Backend::Auto the CPU is used, Backend::Cuda throws UsageError.
  bool engagement = false;
  // Fixtures (vises, clamps): never cut, every tool part checked against them. Grids of the
  // stock's voxel size (Stock::fromBlank of a box or a mesh).
  std::vector<std::shared_ptr<const Stock>> fixtures;
};

class Simulation {
 public:
  // `tools` by tool number (T word); a map with one entry serves every tool number.
  // Throws UsageError for an empty map or a backend that is not available.
  Simulation(Stock& stock, std::map<int, Cutter> tools, const SimulationOptions& opts = {});
  ~Simulation();
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  // Cuts the moves in order (they are appended to moves()). Throws InputError (line) for a move
  // whose tool number has no cutter, CancelledError once Ctrl-C was pressed (cancelRequested,
  // core/progress.h; polled per move and inside a batch, so within a fraction of a second; the
  // stock is then partly cut).
  void run(const gcode::MoveList& moves);
  // The same, taking the list over when it is the first (no copy; `moves` is left empty).
  void run(gcode::MoveList&& moves);
  // Brings the stock up to date on the host and compacts it; call before reading the stock.
  void finish();

  const gcode::MoveList& moves() const { return moves_; }
  const std::vector<Finding>& findings() const { return findings_; }
  // Findings per kind including those beyond maxFindings.
  const std::map<std::string, size_t>& findingCounts() const { return counts_; }
  Backend backend() const { return backend_->backend(); }
  size_t primitives() const { return primitives_; }
  double voxel() const { return stock_.spec().voxel; }
  const Cutter& cutterFor(int toolNumber) const;  // throws InputError when none
  // The collision result so far (events per move and class, clearance and needed stick-out per
  // tool as "T<n>"); complete after finish().
  Collisions collisions() const;

  // What the removal recorded per move (SimulationOptions::engagement; removal_impl.h
  // EngageView): bins along each move and their spans. Empty vectors when not recorded.
  struct EngagementRecord {
    std::vector<uint32_t> binStart;        // per move, moves + 1 entries
    std::vector<unsigned long long> mass;  // per bin: volume fraction × 65536 summed
    std::vector<int> hlo, hhi;             // per bin: heights above the tip (1/8 voxel)
    std::vector<int> slo, shi;             // per move: lateral offsets (1/8 voxel)
  };
  const EngagementRecord& engagementRecord() const { return eng_; }

 private:
  void cutFrom(size_t first);  // cuts moves_[first..]
  void flush();
  void applyBatch(std::vector<CutPrimitive>& prims);
  void processGroup();
  bool risky(const CutPrimitive& c) const;
  void takeChecks(const CheckResult* r, size_t n, bool fixture, const StockSpec& spec);
  void appendMove(const gcode::Move& m, uint32_t index, uint32_t tool);
  uint32_t toolIndex(int toolNumber, int line);
  void addFinding(const char* kind, uint32_t move, const float* at, const std::string& msg);

  Stock& stock_;
  std::map<int, Cutter> tools_;
  std::vector<ToolShape> shapes_;
  std::map<int, uint32_t> shapeOf_;
  SimulationOptions opts_;
  std::unique_ptr<RemovalBackend> backend_;
  PrimitiveContext ctx_;
  gcode::MoveList moves_;
  std::vector<CutPrimitive> pending_;
  std::vector<PrimResult> results_;
  std::vector<Finding> findings_;
  std::map<std::string, size_t> counts_;
  std::vector<uint8_t> reported_;  // per move: finding kinds already reported (bit mask)
  size_t primitives_ = 0;
  // Collision checking (collision.h).
  bool checking_ = false;
  uint32_t nShapes_ = 0;                   // shapes_ holds nShapes_ full + nShapes_ flute-only
  std::vector<CheckShape> checkShapes_;    // against the stock
  std::vector<CheckShape> fixtureShapes_;  // against fixtures (the flutes too)
  std::vector<CutPrimitive> group_;
  std::vector<CheckResult> checkResults_;
  double mlo_[3], mhi_[3], mr_ = 0;
  std::vector<CollisionEvent> events_;
  std::map<std::pair<uint32_t, int>, size_t> eventOf_;  // (move, class) -> events_ index
  std::map<std::string, size_t> eventCounts_;
  std::map<std::string, ToolClearance> perTool_;
  // Engagement recording.
  EngagementRecord eng_;
  std::vector<uint32_t> massOf_;
  detail::EngageView engView_{};
  void prepareEngagement(size_t first);
};

}  // namespace voxcam::simulator
