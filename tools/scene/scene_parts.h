#pragma once
// Built-in parts for scenes ({"part": {"generate": NAME}}), so the bundled scenes need no
// committed meshes. All closed and outward; millimetres.
//   hemisphere_plate  R 20 hemisphere centred (30, 30, 10) on a 60×60×10 plate (top z = 30)
//   freeform_mold     a die-and-mold freeform surface over an 80×60 block (the paper's fig. 20)
//   compound          a freeform surface intersected with a cylinder and a plane, a sphere added:
//                     creases between patches (the paper's fig. 19)
//   pocket            a 50×40×20 block with a 30×20×8 pocket, vertical walls, sharp corners
//   plate             a 40×30×10 block (the gouge demo)
#include <string>
#include <vector>

#include "core/mesh.h"

namespace voxcam::scene {

std::vector<std::string> generatedPartNames();
// Throws InputError for an unknown name.
Mesh generatePart(const std::string& name, double resolution = 0.25);

// A block [x0,x1]×[y0,y1]×[0,height] with an axis-aligned rectangular pocket [px0,px1]×[py0,py1]
// of `depth` (vertical walls, sharp internal corners), as a closed manifold without T-junctions.
Mesh pocketBlockMesh(double x0, double y0, double x1, double y1, double height, double px0,
                     double py0, double px1, double py1, double depth);

}  // namespace voxcam::scene
