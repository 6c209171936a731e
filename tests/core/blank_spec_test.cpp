#include "core/blank_spec.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "core/errors.h"

namespace voxcam {
namespace {

TEST(BlankSpec, Box) {
  const BlankSpec b = BlankSpec::parse("box:0,-5,-10,50,40.5,0");
  EXPECT_EQ(b.kind, BlankSpec::Box);
  EXPECT_EQ(b.box.min, Vec3d(0, -5, -10));
  EXPECT_EQ(b.box.max, Vec3d(50, 40.5, 0));
  EXPECT_EQ(b.bounds().min, b.box.min);
  EXPECT_EQ(b.bounds().max, b.box.max);
  EXPECT_EQ(b.describe(), "box 0,-5,-10 .. 50,40.5,0");
}

TEST(BlankSpec, Cylinder) {
  const BlankSpec b = BlankSpec::parse("cyl:0,80,12.5");
  EXPECT_EQ(b.kind, BlankSpec::Cylinder);
  EXPECT_EQ(b.x0, 0);
  EXPECT_EQ(b.x1, 80);
  EXPECT_EQ(b.radius, 12.5);
  EXPECT_EQ(b.bounds().min, Vec3d(0, -12.5, -12.5));
  EXPECT_EQ(b.bounds().max, Vec3d(80, 12.5, 12.5));
  EXPECT_EQ(b.describe(), "cylinder x 0..80 r 12.5");
}

TEST(BlankSpec, AnythingElseIsAMeshPath) {
  for (const char* s : {"stock.stl", "dir/box.obj", "/abs/cyl.ply", "box.stl"}) {
    const BlankSpec b = BlankSpec::parse(s);
    EXPECT_EQ(b.kind, BlankSpec::Mesh);
    EXPECT_EQ(b.meshPath, s);
    EXPECT_TRUE(b.bounds().empty());
  }
}

TEST(BlankSpec, BadStringsAreInputErrors) {
  const std::vector<std::string> bad = {"",
                                        "box:",
                                        "box:0,0,0,1,1",
                                        "box:0,0,0,1,1,1,1",
                                        "box:0,0,0,0,1,1",
                                        "box:1,0,0,0,1,1",
                                        "box:0,0,5,1,1,-5",
                                        "box:0,0,0,1,1,nan",
                                        "box:0,0,0,1,1,x",
                                        "box:0,0,0,1,,1",
                                        "cyl:0,10,0",
                                        "cyl:0,10,-1",
                                        "cyl:10,0,5",
                                        "cyl:5,5,5",
                                        "cyl:0,10",
                                        "cyl:0,10,inf"};
  for (const std::string& s : bad) {
    try {
      BlankSpec::parse(s);
      ADD_FAILURE() << "accepted '" << s << "'";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("blank '" + s + "'"), std::string::npos) << e.what();
    }
  }
  try {
    BlankSpec::parse("box:1,0,0,0,1,1");
  } catch (const InputError& e) {
    EXPECT_STREQ(
        e.what(),
        "blank 'box:1,0,0,0,1,1': x1 = 0 is below x0 = 1 (the box must have a positive size)");
  }
}

}  // namespace
}  // namespace voxcam
