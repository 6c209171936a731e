#pragma once
// Mesh validation (CGAL): is it a closed, consistently oriented, non-self-intersecting solid?
// And safe repairs (--repair): orientation, duplicate faces, degenerate faces.
#include <string>
#include <vector>

#include "core/mesh.h"

namespace voxcam {

struct MeshReport {
  size_t triangles = 0;
  size_t vertices = 0;
  // Edge counts ignore zero-area faces: a crack closed only by a sliver is a hole.
  size_t boundaryEdges = 0;        // edges used by one triangle (holes)
  size_t nonManifoldEdges = 0;     // edges used by more than two triangles
  size_t inconsistentEdges = 0;    // edges whose two triangles traverse them the same way
  size_t degenerateFaces = 0;      // zero area or repeated vertex
  size_t duplicateFaces = 0;       // same vertex set as another face
  size_t selfIntersections = 0;    // pairs of intersecting faces (not sharing an edge/vertex)
  // Consistent, no non-manifold edge, but negative volume: closed, or with holes small enough
  // that the volume's sign is meaningful (beet_mm.stl: 3 boundary edges, wound inward).
  bool insideOut = false;
  double volume = 0;
  double area = 0;

  bool closed() const { return boundaryEdges == 0 && nonManifoldEdges == 0; }
  bool valid() const;              // a solid voxcam can voxelize as is
  std::string summary() const;     // readable multi-line report
  std::vector<std::string> problems() const;  // one line per problem, empty when valid
};

struct MeshCheckOptions {
  bool selfIntersections = true;   // costs an AABB-tree pass
};

// Counts the problems above; a bad mesh is reported, not thrown (only an index out of range
// throws InternalError: a bug, not bad input). Degenerate means exactly collinear corners
// (CGAL's exact predicate) or a repeated vertex index.
MeshReport checkMesh(const Mesh& mesh, const MeshCheckOptions& opts = {});

struct RepairResult {
  size_t removedDegenerate = 0, removedDuplicates = 0, flippedFaces = 0;
  bool reversedWhole = false;
  size_t splitFaces = 0;  // neighbours of zero-area slivers split at the sliver's middle vertex
};

// Repairs what is safe to repair: removes degenerate and duplicate faces, makes orientation
// consistent per connected component and outward (a shell nested in an odd number of closed
// shells faces inward: a cavity). A zero-area sliver (a, m, b) with m on ab is removed and the
// one face across ab is split at m, which closes the crack exactly. Does not fill holes.
RepairResult repairMesh(Mesh& mesh);

// Refuses a part smaller in X and Y than the finishing tool's diameter: none of its shape can be
// cut, and the usual cause is a part modelled in inches (meshes are read as mm). Throws
// InputError "part is 2 x 1 mm in XY, smaller than the finishing tool (D 3 mm) ..." at `where`.
void checkPartFitsTool(const Aabb& partBox, double toolDiameter, const std::string& where);

}  // namespace voxcam
