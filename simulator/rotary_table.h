#pragma once
// One rotary axis per program: A (about X: the workpiece turns about the machine's X axis through
// the work origin; the removal kernels model it, removal_impl.h), B (the same about Y: a 4th-axis
// table on a horizontal spindle, or a tilting trunnion; CutPrimitive::axis 1) or C (a rotary
// table about Z). Under C the tool stays parallel to Z, so the workpiece sees ordinary 3-axis
// motion along a curve: each move is folded into straight motions in the workpiece frame before
// the simulation (the same convention as A and B: the tip at C sits at R_z(C)·p in the workpiece
// frame, C counter-clockwise seen from +Z; under A or B at R_x(A)·p, R_y(B)·p). Two rotary axes
// in one program (5-axis work) are InputErrors naming the lines.
#include "gcode/move.h"

namespace voxcam::simulator {

enum class RotaryAxis { None, A, B, C };

// The rotary axis the program turns. Throws InputError (lines) for several axes.
RotaryAxis programRotaryAxis(const gcode::MoveList& moves);

// The moves with C folded in: every move where C is not zero at both ends becomes straight
// pieces between points R_z(C)·p sampled so that no point of the tool within `reach` mm of the
// Z axis strays more than `tolMm` from its true circular path (angle step √(8·tol/reach)); arcs
// are first cut into chords of sagitta tolMm / 4. The pieces keep the move's line, feed, tool
// and kind (an arc's pieces are feeds); C is zero in the result. Moves without C are copied.
gcode::MoveList foldRotaryTable(const gcode::MoveList& moves, double reach, double tolMm);

// The largest distance from the Z axis of any tip position of the program (mm): the reach of
// foldRotaryTable is this plus the largest cutter radius.
double maxRadiusAboutZ(const gcode::MoveList& moves);

}  // namespace voxcam::simulator
