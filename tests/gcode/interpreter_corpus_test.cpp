// Every posted program of the shared corpus interprets; the motion counts (rapid / feed / arc)
// are the ones LinuxCNC 2.9's rs274 emits for the same files (corpus SOURCES.md, "Oracle").
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "core/errors.h"
#include "gcode/interpreter.h"

using namespace voxcam;
using namespace voxcam::gcode;

namespace {

struct Counts {
  int rapid = 0, feed = 0, arc = 0;
};

class CountingSink : public MoveSink {
 public:
  void onMove(const Move& m) override {
    if (m.kind == MoveKind::Rapid) ++c.rapid;
    else if (m.kind == MoveKind::Feed) ++c.feed;
    else ++c.arc;
  }
  Counts c;
};

std::string corpus(const std::string& name) {
  return std::string(VOXCAM_CORPUS) + "/gcode/" + name;
}

struct Case {
  const char* file;
  Counts expected;
  Units units = Units::Mm;
  Dialect dialect = Dialect::LinuxCNC;
};

const Case kCases[] = {
    {"fusion_linuxcnc_HEMA-P027.ngc", {135, 3829, 105}},
    {"fusion_linuxcnc_HEMA-P016-D.197_peck.ngc", {74, 32, 0}},
    {"fusion_linuxcnc_clamp_3d_ballnose.ngc", {5, 8711, 369}},
    {"estlcam11_crankyanker_7T.ngc", {85, 782, 111}, Units::Inch},
    {"fusion_grbl_1121_btn8copies_20bit.nc", {4, 3551, 1723}},
    {"fusion_4axis_4006_spiral_flutes.nc", {14, 16636, 4}},
    {"unknowncam_4axis_FourAxisSurface_finishPass_inch.nc", {6, 4306, 0}},
    {"vectric_rotary_40mm_Cube_45deg_raster.gcode", {8, 3302, 0}},
    {"maxnc_post_4axis_TrainDriveShaft.nc", {6, 3508, 0}},
    {"freecad_grbl_post_Top_board_G83.nc", {83, 64, 100}},
    {"fanucstyle_Polarization_adjast.tap", {46, 386, 1176}},
    {"cambam_enclosure.nc", {79, 994, 3287}},
    {"sketchucam_arc_rword_test.gcode", {4, 28, 168}},
    {"unknowncam_flower_mold_3d_inch.nc", {7, 16553, 0}},
    {"pycam051_tiny_cat_outline.ngc", {16, 2808, 0}},
    {"unknowncam_botomata_bottom_3tools_G55.nc", {596, 3096, 2384}},
    {"blendercam_fabex_Waterline_OCL.gcode", {52, 4726, 0}},
};

}  // namespace

TEST(InterpreterCorpus, MotionCountsMatchLinuxCnc) {
  if (!std::filesystem::exists(corpus(""))) GTEST_SKIP() << "corpus absent";
  for (const Case& c : kCases) {
    SCOPED_TRACE(c.file);
    InterpreterOptions o;
    o.defaultUnits = c.units;
    o.dialect = c.dialect;
    o.onWarning = [](const Diagnostic&) {};
    Interpreter interp(o);
    CountingSink sink;
    ASSERT_NO_THROW(interp.runFile(corpus(c.file), sink));
    EXPECT_EQ(sink.c.rapid, c.expected.rapid);
    EXPECT_EQ(sink.c.feed, c.expected.feed);
    EXPECT_EQ(sink.c.arc, c.expected.arc);
  }
}

TEST(InterpreterCorpus, ThreadmillNeedsADiameterForItsCompensation) {
  if (!std::filesystem::exists(corpus(""))) GTEST_SKIP() << "corpus absent";
  InterpreterOptions o;
  o.onWarning = [](const Diagnostic&) {};
  Interpreter interp(o);
  CountingSink sink;
  try {
    interp.runFile(corpus("threadmill_G91_helical_G42.gcode"), sink);
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no diameter known for tool 8"), std::string::npos)
        << e.what();
    EXPECT_EQ(e.location().line, 5);
  }
  EXPECT_EQ(sink.c.feed, 1);  // the G1 Z-0.6533 before the G42 line
}

// A posted thread-milling program (G91, G42 D08, R-format helical arcs outward): with the
// tool's diameter known (the CLI's --tool), every arc is cut one tool radius outside the
// programmed one (G42 on a counter-clockwise arc keeps the tool away from its centre).
TEST(InterpreterCorpus, ThreadmillArcsAreOffsetByTheToolRadius) {
  if (!std::filesystem::exists(corpus(""))) GTEST_SKIP() << "corpus absent";
  InterpreterOptions o;
  o.onWarning = [](const Diagnostic&) {};
  o.compDiameter = 2.54;
  MoveList moves;
  try {
    moves = interpretFile(corpus("threadmill_G91_helical_G42.gcode"), o);
    FAIL() << "expected the error of line 19 (two T words, as rs274)";
  } catch (const InputError& e) {
    EXPECT_EQ(e.location().line, 19) << e.what();
  }
  Interpreter interp(o);
  MoveCollector c;
  EXPECT_THROW(interp.runFile(corpus("threadmill_G91_helical_G42.gcode"), c), InputError);
  const double programmedR[] = {0.0939, 0.1179, 0.1185, 0.1191, 0.1196,
                                0.1202, 0.1207, 0.1213, 0.1218, 0.0975};
  int arcs = 0, corners = 0;
  for (const Move& m : c.moves) {
    if (m.kind != MoveKind::Arc) continue;
    if (std::abs((m.to.head<2>() - m.center.head<2>()).norm() - 1.27) < 1e-9) {
      ++corners;  // an arc of the tool radius about a programmed corner (the entry's)
      continue;
    }
    ASSERT_LT(arcs, 10);
    const double want = programmedR[arcs] * 25.4 + 1.27;
    EXPECT_NEAR((m.to.head<2>() - m.center.head<2>()).norm(), want, 1e-3) << "line " << m.line;
    EXPECT_EQ(m.line, 7 + arcs);
    EXPECT_FALSE(m.cw);
    ++arcs;
  }
  // Line 16's arc is still waiting for the next move when line 19 fails (rs274 sends 12 moves
  // too: entry, corner, 9 arcs, and the G1 before G42).
  EXPECT_EQ(arcs, 9);
  EXPECT_LE(corners, 1);
}

TEST(InterpreterCorpus, HeatSunkG73BareAxisAfterG80) {
  if (!std::filesystem::exists(corpus(""))) GTEST_SKIP() << "corpus absent";
  const std::string f = corpus("fusion_HeatSunk_drill_G73.tap");
  {
    InterpreterOptions o;
    o.onWarning = [](const Diagnostic&) {};
    Interpreter interp(o);
    CountingSink sink;
    try {
      interp.runFile(f, sink);
      FAIL() << "expected LinuxCNC's error";
    } catch (const InputError& e) {
      EXPECT_EQ(e.location().line, 18) << e.what();
    }
    // LinuxCNC produces the first cycle: 28 rapids, 24 feeds.
    EXPECT_EQ(sink.c.rapid, 28);
    EXPECT_EQ(sink.c.feed, 24);
  }
  {
    InterpreterOptions o;
    o.dialect = Dialect::Fanuc;
    o.onWarning = [](const Diagnostic&) {};
    Interpreter interp(o);
    CountingSink sink;
    EXPECT_NO_THROW(interp.runFile(f, sink));
    EXPECT_GT(sink.c.rapid, 28);
  }
}
