#pragma once
// Iso-surface extraction from the sparse byte grid (SdfGridView): the 128 level as a closed,
// consistently oriented triangle Mesh (outward = towards lower bytes, i.e. out of the material),
// vertices shared between cells. Used by the simulator's STL/PLY export and by render/.
//
// Marching cubes with a case table generated at start-up by walking the cube's faces: on each face
// the crossing points are joined entry -> next exit (counter-clockwise seen from outside), which
// separates diagonal inside corners on ambiguous faces; both cells sharing a face make the same
// choice, so the surface has no cracks. Cells whose 2×2×2 block of bricks is uniform are skipped,
// so the work follows the surface. Cells reaching one voxel beyond the grid see 0 there, so
// material touching the grid's edge is closed off.
#include "core/mesh.h"
#include "core/sdf_grid_view.h"

namespace voxcam {

// Extracts the iso-surface at `iso` (bytes). Runs on OpenMP threads; deterministic output order.
Mesh marchingCubes(const SdfGridView& grid, float iso = 128.0f);

}  // namespace voxcam
