#pragma once
// Engagement per move (issue 25) from what the removal recorded while cutting
// (Simulation::engagementRecord): removed volume, removal rate at the programmed feed, radial
// engagement ae, axial depth ap, engagement angle and the chip thickness for the flute count.
//
// Model (flat-bottomed cut, tool radius R at the top of the engagement):
//   * ap = span of heights above the tip of the voxels whose centre the move turned from
//     material into air, plus one voxel; ae = span of their lateral offsets from the feed
//     direction, plus one voxel, clamped to [−R, R] on each side (an edge within a voxel is the
//     edge), narrowed for level moves to the largest removed cross-section / ap over 5 bins;
//   * the cutting edge sweeps the front half circle; a point at lateral offset s sits at angle θ
//     with s = R·cos θ, so the engaged arc is θ1 = acos(s_hi/R) .. θ2 = acos(s_lo/R) and the
//     engagement angle φ = θ2 − θ1 (a slot: 180°; a side cut of ae: acos(1 − 2·ae/D));
//   * chip thickness at θ is fz·sin θ (fz = feed / (flutes · rpm)): the maximum hex is fz where
//     the arc holds 90°, else fz·max(sin θ1, sin θ2) (fz·sin φ for a side cut under 90°); the
//     mean is fz·(cos θ1 − cos θ2)/φ. A descending move's horizontal edges see fz·cos α and its
//     bottom edges fz·sin α (α the descent angle): hex = fz·max(cos α·k, sin α);
//   * cutting force per Kienzle: kc = kc1.1 · hm^(−mc) (N/mm², hm in mm, at least 0.01 mm where
//     the law is fitted), power kc·Q/60e6 kW (Q in mm³/min).
// A move "cuts" when some voxel centre went from material to air or its mean removed
// cross-section is at least a voxel face; else it is in air.
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/cutter.h"
#include "gcode/move.h"
#include "simulator/simulation.h"

namespace voxcam::simulator {

// Specific cutting force of a material (Kienzle), a chip load to hold and an optional spindle
// power limit.
struct Material {
  std::string name;
  double kc11 = 0;        // N/mm² at a chip of 1 mm × 1 mm
  double mc = 0;          // Kienzle exponent
  double chipLoadMm = 0;  // max chip thickness to hold (0: none given)
  double maxPowerKw = 0;  // 0: no limit
};

// "aluminium-6061" | "steel-1045" | "p20" (README: material presets, with their sources) or a
// JSON file {"name", "kc1_1", "mc", "chip_load_mm", "max_power_kw"}. Throws InputError for an
// unknown name, a missing file or bad values.
Material loadMaterial(const std::string& nameOrPath);
std::vector<std::string> materialPresetNames();

struct MoveEngagement {
  bool cuts = false;
  double volumeMm3 = 0, lengthMm = 0;
  double apMm = 0, aeMm = 0, angleRad = 0, radiusMm = 0;
  double sLo = 0, sHi = 0;  // lateral span, mm (clamped to ±radius)
  double theta1 = 0, theta2 = 0;
  double descent = 0;  // α, rad (0: level or rising)
  double fzMm = 0;     // feed per tooth at the programmed feed (0: flutes or rpm unknown)
  double hexMm = 0, hmMm = 0;
  double mrrMm3Min = 0;
  double powerKw = 0;  // with a material
  // Chip-thickness factor hex / fz (geometry only).
  double hexFactor() const;
};

// `e` with its lateral span narrowed to `ae` from the side away from the tool edge that bounds
// it (angles recomputed); `e` itself when ae is not smaller.
MoveEngagement narrowEngagement(const MoveEngagement& e, double ae);

struct EngagementParams {
  int flutes = 0;         // 0: the tool's (Cutter::assembly().flutes)
  double spindleRpm = 0;  // 0: the program's S word
  std::optional<Material> material;
};

// Flutes of a move's tool after the override (0: unknown).
int flutesFor(const Cutter& c, const EngagementParams& p);

// Per move of sim.moves() (the record must have been kept, SimulationOptions::engagement).
std::vector<MoveEngagement> computeEngagement(const Simulation& sim, const EngagementParams& p);

// The quantities at feed `feed` (mm/min) of a move whose geometry is `e`.
MoveEngagement atFeed(const MoveEngagement& e, const gcode::Move& m, double feed, int flutes,
                      double rpm, const std::optional<Material>& mat);

// Removed cross-section (mm²) per bin of a move and the ap per bin (mm), bins along the move's
// horizontal length (engagement record; one bin for arcs and rotary moves).
struct MoveProfile {
  std::vector<double> area, ap;
  double binLengthMm = 0;
};
MoveProfile moveProfile(const Simulation& sim, size_t move);

// One JSON object per move (the --engagement FILE lines): line, tool, kind, feed, volume_mm3,
// mrr_mm3_min, ae_mm, ap_mm, angle_deg, fz_mm, hex_mm, hm_mm (and power_kw with a material).
nlohmann::json engagementJson(const gcode::Move& m, const MoveEngagement& e, bool withPower);

// Per-tool summaries ("T1": cutting moves, air moves, removed volume, peak and mean of ae, ap,
// angle, hex and MRR): the "engagement" block of simulate's metrics.
nlohmann::json engagementSummary(const gcode::MoveList& moves, const std::vector<MoveEngagement>& e,
                                 bool withPower);

// Writes one engagementJson line per move to path (temporary name, renamed on success).
void writeEngagementLines(const std::string& path, const gcode::MoveList& moves,
                          const std::vector<MoveEngagement>& e, bool withPower);

}  // namespace voxcam::simulator
