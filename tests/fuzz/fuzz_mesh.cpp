// libFuzzer target: mesh loading (core/mesh.h: assimp behind our STL precheck, NaN/Inf and index
// checks, welding) and the CGAL checks and repair of core/mesh_check.h on whatever loads. The
// first byte picks the file extension (STL, OBJ, PLY, OFF, 3MF), the rest is the file; loadMesh
// reads paths, so each input goes through one scratch file per process.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>

#include "core/mesh.h"
#include "core/mesh_check.h"
#include "core/voxelize.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  voxcam::fuzz::quiet();
  if (size == 0) return 0;
  static const char* kExt[] = {".stl", ".obj", ".ply", ".off", ".3mf"};
  const std::string path = "/tmp/voxcam_fuzz_mesh_" + std::to_string(getpid()) + kExt[data[0] % 5];
  {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(data) + 1, std::streamsize(size - 1));
  }
  voxcam::fuzz::expectClean([&] {
    voxcam::Mesh m = voxcam::loadMesh(path);
    // Self-intersection tests are quadratic in the worst case: only on small meshes.
    voxcam::MeshCheckOptions co;
    co.selfIntersections = m.size() <= 2000;
    const voxcam::MeshReport r = voxcam::checkMesh(m, co);
    (void)r.summary();
    (void)voxcam::countOpenEdges(m);
    if (m.size() <= 20000) voxcam::repairMesh(m);
  });
  unlink(path.c_str());
  return 0;
}
