// The tool assembly form of TOOL (INTERFACES.md next wave), holder presets, tool libraries
// (Fusion 360, CAMotics) and their bad inputs: one error naming the tool and the field.
#include <gtest/gtest.h>

#include <string>

#include "core/cutter.h"
#include "core/errors.h"
#include "core/tool_library.h"

namespace voxcam {
namespace {

std::string errorOf(const std::string& spec) {
  try {
    Cutter::parse(spec);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(ToolAssembly, JsonFormGivesCutterNeckShankAndHolder) {
  const Cutter c = Cutter::parse(
      R"({"type": "bull", "D": 6, "r": 1, "flute": 15, "flutes": 3, "stickout": 25,
          "shank_d": 6, "neck": {"d": 5.5, "length": 20},
          "holder": [{"h": 40, "d": 30}, {"h": 20, "d": 50, "d_top": 40}]})");
  EXPECT_EQ(c.kind(), CutterKind::Bull);
  EXPECT_DOUBLE_EQ(c.radius(), 3);
  EXPECT_DOUBLE_EQ(c.params().R2, 1);
  EXPECT_DOUBLE_EQ(c.fluteLength(), 15);
  EXPECT_DOUBLE_EQ(c.stickout(), 25);
  EXPECT_DOUBLE_EQ(c.shankRadius(), 3);
  const ToolAssembly& a = c.assembly();
  EXPECT_DOUBLE_EQ(a.neckDiameter, 5.5);
  EXPECT_DOUBLE_EQ(a.neckLength, 20);
  ASSERT_EQ(a.holder.size(), 2u);
  EXPECT_DOUBLE_EQ(a.holder[0].dTop, 30);  // d_top defaults to d
  EXPECT_DOUBLE_EQ(a.holder[1].dTop, 40);
  EXPECT_DOUBLE_EQ(a.holderHeight(), 60);
  EXPECT_EQ(a.flutes, 3);
  EXPECT_TRUE(c.hasHolder());
}

TEST(ToolAssembly, PresetsAndOldSpellings) {
  for (const char* p : {"ER16", "ER25", "ER32", "shrink-fit", "side-lock", "er32"}) {
    const Cutter c = Cutter::parse(std::string(R"({"type": "flat", "D": 6, "flute": 12,
                                                   "stickout": 30, "holder": ")") +
                                   p + "\"}");
    EXPECT_FALSE(c.assembly().holder.empty()) << p;
    for (const RevolvedSegment& s : c.assembly().holder) {
      EXPECT_GT(s.h, 0) << p;
      EXPECT_GT(s.d, 0) << p;
    }
  }
  EXPECT_DOUBLE_EQ(holderPreset("ER32")[0].d, 50);  // the ER32 nut
  // Old spellings stay valid and have no holder.
  EXPECT_FALSE(Cutter::parse("ball:6").hasHolder());
  EXPECT_DOUBLE_EQ(Cutter::parse("ball:6:@25").fluteLength(), 25);
  EXPECT_DOUBLE_EQ(Cutter::parse(R"({"R1": 3, "flute_length": 20})").fluteLength(), 20);
  // The generalized form takes assembly keys too.
  EXPECT_TRUE(
      Cutter::parse(R"({"R2": 3, "flute": 10, "stickout": 20, "holder": "ER16"})").hasHolder());
}

TEST(ToolAssembly, BadInputNamesTheField) {
  EXPECT_NE(errorOf(R"({"type": "flat", "D": 6, "holder": [{"h": -3, "d": 30}]})")
                .find("holder[0].h = -3 must be > 0"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"type": "flat", "D": 6, "holder": [{"h": 3, "d": 0}]})")
                .find("holder[0].d = 0 must be > 0"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"type": "flat", "D": 6, "holder": [{"h": 3, "d": 30, "d_top": -1}]})")
                .find("holder[0].d_top"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"type": "flat", "D": 6, "flute": 20, "stickout": 15})")
                .find("stickout = 15 is shorter than the flutes (20 mm)"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"type": "flat", "D": 6, "holder": "ER99"})").find("unknown preset 'ER99'"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"type": "flat", "D": 6, "holder": [{"h": 3}]})").find("holder[0].d"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"type": "flat", "D": 6, "flute": 15, "stickout": 30,
                       "neck": {"d": 5, "length": 10}})")
                .find("neck.length = 10"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"type": "flat", "D": 6, "bogus": 1})").find("unknown key 'bogus'"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"type": "bull", "D": 6})").find("needs key 'r'"), std::string::npos);
  EXPECT_NE(errorOf(R"({"D": 6})").find("need key 'type'"), std::string::npos);
  // The message starts with the tool.
  EXPECT_EQ(errorOf(R"({"type": "flat", "D": 6, "holder": "X"})").rfind("tool '", 0), 0u);
}

const char* kFusion = R"({"data": [
  {"type": "flat end mill", "unit": "millimeters", "description": "6mm 3FL",
   "geometry": {"DC": 6, "LCF": 15, "LB": 28, "OAL": 60, "SFDM": 6, "NOF": 3},
   "holder": {"segments": [{"height": 22.5, "lower-diameter": 50, "upper-diameter": 50},
                           {"height": 30, "lower-diameter": 50, "upper-diameter": 56}]},
   "post-process": {"number": 2}},
  {"type": "ball end mill", "unit": "inches",
   "geometry": {"DC": 0.25, "LCF": 0.75, "LB": 1.25, "SFDM": 0.25},
   "post-process": {"number": 5}},
  {"type": "holder", "segments": []}
]})";

TEST(ToolLibrary, Fusion360Export) {
  const auto lib = parseToolLibrary(kFusion, "lib.json");
  ASSERT_EQ(lib.size(), 2u);
  const Cutter& t2 = lib.at(2);
  EXPECT_EQ(t2.kind(), CutterKind::Flat);
  EXPECT_DOUBLE_EQ(t2.fluteLength(), 15);
  EXPECT_DOUBLE_EQ(t2.stickout(), 28);
  ASSERT_EQ(t2.assembly().holder.size(), 2u);
  EXPECT_DOUBLE_EQ(t2.assembly().holder[1].dTop, 56);
  const Cutter& t5 = lib.at(5);
  EXPECT_EQ(t5.kind(), CutterKind::Ball);
  EXPECT_NEAR(t5.diameter(), 6.35, 1e-12);
  EXPECT_NEAR(t5.stickout(), 31.75, 1e-12);
}

TEST(ToolLibrary, CamoticsToolTable) {
  const auto lib = parseToolLibrary(
      R"({"1": {"units": "mm", "shape": "cylindrical", "length": 20, "diameter": 6},
          "3": {"units": "inch", "shape": "ballnose", "length": 1, "diameter": 0.125},
          "4": {"shape": "snubnose", "length": 10, "diameter": 6, "snub_diameter": 4}})",
      "tools.json");
  ASSERT_EQ(lib.size(), 3u);
  EXPECT_DOUBLE_EQ(lib.at(1).fluteLength(), 20);
  EXPECT_EQ(lib.at(3).kind(), CutterKind::Ball);
  EXPECT_NEAR(lib.at(3).diameter(), 3.175, 1e-12);
  EXPECT_EQ(lib.at(4).kind(), CutterKind::Bull);
  EXPECT_DOUBLE_EQ(lib.at(4).params().R2, 1);
}

std::string libError(const std::string& text) {
  try {
    parseToolLibrary(text, "lib.json");
  } catch (const InputError& e) {
    return std::string(e.what()) + " @ " + e.where();
  }
  return "";
}

TEST(ToolLibrary, BadLibrariesNamePathAndJsonPath) {
  EXPECT_NE(libError("{").find("bad JSON"), std::string::npos);
  EXPECT_NE(libError("{").find("lib.json"), std::string::npos);
  const std::string noGeom =
      libError(R"({"data": [{"type": "flat end mill", "post-process": {"number": 7}}]})");
  EXPECT_NE(noGeom.find("T7"), std::string::npos) << noGeom;
  EXPECT_NE(noGeom.find("geometry"), std::string::npos) << noGeom;
  const std::string badDc = libError(
      R"({"data": [{"type": "flat end mill", "geometry": {"DC": "6"}, "post-process": {"number": 1}}]})");
  EXPECT_NE(badDc.find("data[0].geometry.DC"), std::string::npos) << badDc;
  EXPECT_NE(badDc.find("lib.json"), std::string::npos) << badDc;
  const std::string badSeg = libError(
      R"({"data": [{"type": "flat end mill", "geometry": {"DC": 6, "LCF": 10, "LB": 20},
          "holder": {"segments": [{"height": 0, "lower-diameter": 30}]},
          "post-process": {"number": 3}}]})");
  EXPECT_NE(badSeg.find("T3"), std::string::npos) << badSeg;
  EXPECT_NE(badSeg.find("holder[0].h"), std::string::npos) << badSeg;
  EXPECT_NE(libError(R"({"x": {"diameter": 6}})").find("tool number"), std::string::npos);
}

}  // namespace
}  // namespace voxcam
