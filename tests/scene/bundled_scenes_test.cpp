// Every bundled scene (scenes/*.json) parses, and its paths resolve.
#include <gtest/gtest.h>

#include <filesystem>

#include "tools/scene/scene.h"

namespace fs = std::filesystem;

TEST(BundledScenes, AllParse) {
  const fs::path dir = fs::path(VOXCAM_TEST_DATA).parent_path().parent_path() / "scenes";
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() != ".json") continue;
    EXPECT_NO_THROW({
      const auto s = voxcam::scene::loadScene(e.path().string());
      EXPECT_EQ(s.name, e.path().stem().string());
    }) << e.path();
    ++n;
  }
  EXPECT_GE(n, 7);
}
