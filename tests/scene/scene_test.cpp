// Scene files: a full scene parses with relative paths resolved; every bad key or value is one
// InputError naming the key path and what was expected; the built-in parts are valid solids of
// the documented size.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/errors.h"
#include "core/mesh_check.h"
#include "tools/scene/scene.h"
#include "tools/scene/scene_parts.h"

namespace fs = std::filesystem;
using namespace voxcam;
using nlohmann::json;

namespace {

json good() {
  return json::parse(R"({
    "name": "t",
    "part": {"generate": "pocket"},
    "blank": "box:0,0,0,50,40,21",
    "tools": {"T1": "flat:6", "T2": "ball:4"},
    "operations": [
      {"type": "rough", "tool": "T1", "stepdown": 3, "stepover": 2.5, "allowance": 0.3},
      {"type": "finish", "tool": "T2", "scallop": 0.01, "angle": 45, "milling": "climb"}
    ],
    "machine": {"post": "grbl", "safe_z": 30, "feed": 1500},
    "simulation": {"voxel": 0.2, "backend": "cpu"},
    "acceptance": {"max_gouge_mm": 0.01, "max_scallop_mm": 0.02},
    "render": {"views": ["iso", "30,45"], "size": [320, 240]}
  })");
}

// The error message of parsing `j`, "" when it parses.
std::string errorOf(const json& j) {
  try {
    scene::parseScene(j, "s.json", "/tmp");
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), "s.json");
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Scene, ParsesAFullScene) {
  const scene::Scene s = scene::parseScene(good(), "s.json", "/tmp");
  EXPECT_EQ(s.name, "t");
  EXPECT_EQ(s.part.kind, scene::PartSource::Generated);
  EXPECT_EQ(s.tools.at("T2"), "ball:4");
  ASSERT_EQ(s.operations.size(), 2u);
  EXPECT_EQ(s.operations[0].type, "rough");
  EXPECT_DOUBLE_EQ(s.operations[0].stepdown, 3);
  EXPECT_EQ(s.operations[1].toolNumber, 2);
  EXPECT_DOUBLE_EQ(s.operations[1].scallop, 0.01);
  EXPECT_EQ(s.operations[1].milling, "climb");
  EXPECT_EQ(s.machine.post, "grbl");
  EXPECT_DOUBLE_EQ(s.machine.safeZ, 30);
  EXPECT_DOUBLE_EQ(s.voxel, 0.2);
  EXPECT_DOUBLE_EQ(s.planVoxel, 0.2);
  EXPECT_EQ(s.backend, "cpu");
  EXPECT_DOUBLE_EQ(s.acceptance.at("max_gouge_mm").get<double>(), 0.01);
  EXPECT_EQ(s.width, 320);
  EXPECT_EQ(s.views.size(), 2u);
}

TEST(Scene, BadKeysAndValuesNameTheirPath) {
  struct Case {
    const char* pointer;  // JSON pointer to change
    json value;           // null: remove
    const char* expect;
  };
  const Case cases[] = {
      {"/operations/1/stepovr", 0.3, "operations[1].stepovr: unknown key"},
      {"/operations/0/stepdown", "3", "operations[0].stepdown: expected a finite number"},
      {"/operations/0/stepdown", -1, "operations[0].stepdown: expected a number > 0"},
      {"/operations/1/type", "drill", "operations[1].type: expected one of rough | finish | relief"},
      {"/operations/1/tool", "T9", "operations[1].tool: expected a key of \"tools\""},
      {"/simulation/voxel", 0, "simulation.voxel: expected a number > 0"},
      {"/simulation/voxels", 1, "simulation.voxels: unknown key"},
      {"/machine/post", "haas", "machine.post: expected one of linuxcnc | grbl | fanuc"},
      {"/tools/T2", "ball:-4", "tools.T2: tool 'ball:-4'"},
      {"/tools/X2", "ball:4", "tools.X2: tool keys are T<number>"},
      {"/blank", "box:0,0,0,1,1", "blank: "},
      {"/part/generate", "teapot", "part.generate: expected one of hemisphere_plate"},
      {"/render/size", json::array({10, 10}), "render.size: expected [width, height]"},
      {"/render/views/1", "sideways", "render.views[1]: expected iso | top | front"},
      {"/acceptance/max_gouge", 1, "acceptance.max_gouge: unknown key"},
      {"/colour", "red", "colour: unknown key"},
  };
  for (const Case& c : cases) {
    json j = good();
    j[json::json_pointer(c.pointer)] = c.value;
    const std::string e = errorOf(j);
    EXPECT_NE(e.find(c.expect), std::string::npos) << c.pointer << ": got '" << e << "'";
  }
  json j = good();
  j.erase("simulation");
  EXPECT_NE(errorOf(j).find("simulation: expected an object"), std::string::npos);
  j = good();
  j["operations"][1].erase("scallop");
  EXPECT_NE(errorOf(j).find("give exactly one of \"stepover\" and \"scallop\""), std::string::npos);
  j = good();
  j["operations"] = json::array({j["operations"][1], j["operations"][0]});
  EXPECT_NE(errorOf(j).find("operations[1]: one roughing operation, before the finishing"),
            std::string::npos);
  j = good();
  j["part"] = json{{"mesh", "no_such_part.stl"}};
  EXPECT_NE(errorOf(j).find("part.mesh: file not found: /tmp/no_such_part.stl"), std::string::npos);
  j = good();
  j["gcode"] = "/nonexistent.ngc";
  EXPECT_NE(errorOf(j).find("gcode: file not found"), std::string::npos);
  EXPECT_NE(errorOf(json::array()).find("the document: expected an object"), std::string::npos);
}

TEST(Scene, LoadReportsJsonSyntaxErrorsWithLineAndColumn) {
  const fs::path p = fs::temp_directory_path() / "voxcam_scene_syntax.json";
  std::ofstream(p) << "{\n  \"name\": \"x\",\n  \"blank\" \"box:0,0,0,1,1,1\"\n}\n";
  try {
    scene::loadScene(p.string());
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("invalid JSON"), std::string::npos);
    EXPECT_NE(e.where().find(":3:"), std::string::npos) << e.where();
  }
  fs::remove(p);
  EXPECT_THROW(scene::loadScene("/nonexistent/scene.json"), InputError);
}

TEST(SceneParts, PocketBlockIsAClosedSolidWithTheRightVolume) {
  const Mesh m = scene::generatePart("pocket");
  const MeshReport r = checkMesh(m);
  EXPECT_TRUE(r.valid());
  EXPECT_FALSE(r.insideOut);
  EXPECT_NEAR(m.volume(), 50.0 * 40 * 20 - 30.0 * 20 * 8, 1e-9);
  EXPECT_NEAR(m.area(), 2 * 50.0 * 40 + 2 * (50.0 + 40) * 20 + 2 * (30.0 + 20) * 8, 1e-9);
}

TEST(SceneParts, GeneratedPartsAreValidSolids) {
  for (const std::string& name : scene::generatedPartNames()) {
    const Mesh m = scene::generatePart(name, 1.0);
    MeshCheckOptions o;
    o.selfIntersections = name == "pocket" || name == "plate";
    const MeshReport r = checkMesh(m, o);
    EXPECT_TRUE(r.closed()) << name;
    EXPECT_FALSE(r.insideOut) << name;
    EXPECT_GT(m.volume(), 0) << name;
  }
  // Hemisphere on plate: plate 60·60·10 plus half a sphere of radius 20 (sampling error < 1 %).
  const Mesh h = scene::generatePart("hemisphere_plate", 0.25);
  EXPECT_NEAR(h.volume(), 36000 + 2.0 / 3 * M_PI * 8000, 0.01 * 16755);
  EXPECT_THROW(scene::generatePart("teapot"), InputError);
}
