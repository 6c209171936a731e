#pragma once
// Linking passes into one operation's point list: stay down between passes when the straight
// connection is gouge-free, otherwise retract to the safe height; ramped or plunged entries;
// collinear points removed within a chord tolerance.
#include <vector>

#include "gcode/toolpath.h"
#include "planner/gouge_free.h"
#include "planner/mesh_drop.h"

namespace voxcam::planner {

struct LinkOptions {
  double safeZ = 10;          // mm, rapid height between passes
  double clearance = 1;       // mm above the local stock (or the entry point) where rapids stop
  double maxStayDown = 0;     // mm: connections longer than this always retract
  double rampAngleDeg = 0;    // entry ramp angle from the horizontal; 0: straight plunge
  double chordTol = 0.001;    // mm, collinear removal tolerance
  // Optional: connections and ramps are also checked on the mesh (a stay-down move crossing a
  // ridge between rays is clear on the height map yet cuts the ridge).
  const MeshDrop* mesh = nullptr;
};

// Removes interior points lying within `tol` of the chord between their kept neighbours and not
// above it (the chord never passes below a removed point, so removal cannot gouge). Returns the
// number removed.
size_t removeCollinear(std::vector<Vec3d>& pts, double tol);

// Replaces each step between neighbouring points that rises or falls steeper than `maxSlope`
// (|Δz| > maxSlope·|Δxy|) by a vertical and a horizontal move at the higher of the two heights:
// up first when climbing, over first when descending. Both points are gouge-free, but the straight
// chord between them is not where the drop height changes abruptly (an edge where the part falls
// away, a wall): the tool would cut the edge on the way down. The higher level is safe where the
// gouge-free height is monotone between the points, which a steep step on a lattice means.
// Returns the number of corners inserted.
size_t staircaseSteepSteps(std::vector<Vec3d>& pts, double maxSlope);

// Is the straight move a → b clear of the part: at every lattice step along it the line is at or
// above the gouge-free height (within 1e-6 mm), on the mesh too when `mesh` is given?
bool straightMoveClear(const DropRequest& drop, const Vec3d& a, const Vec3d& b,
                       const MeshDrop* mesh = nullptr);

// The operation's points: for each pass an entry (rapid above, plunge or ramp), the pass as feed
// moves, a connection to the next pass (feed if clear and short, otherwise retract), and a final
// retract. `stock` (optional) gives the local stock top for entry heights; `entryTops`
// (optional, one per pass, from roughingPasses) overrides it with the stock as it stood when the
// pass was cut — needed when `stock` already holds the result of all passes.
std::vector<gcode::ToolpathPoint> linkPasses(const std::vector<std::vector<Vec3d>>& passes,
                                             const DropRequest& drop, const DropMap* stock,
                                             const LinkOptions& opts,
                                             const std::vector<double>* entryTops = nullptr);

}  // namespace voxcam::planner
