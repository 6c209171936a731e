#include "core/mesh.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/errors.h"
#include "core/mesh_test_util.h"

namespace voxcam {
namespace {

using testing::icosphere;
using testing::roundedToFloat;
using testing::TempDir;
using testing::unitCube;
using testing::writeAsciiStl;
using testing::writeBinaryStl;

constexpr double kIcoR = 10.0;

// Volume of a polyhedron star-shaped about the origin computed another way: a cone per face,
// area times the plane's distance from the origin over three.
double coneVolume(const Mesh& m) {
  double v = 0;
  for (size_t t = 0; t < m.size(); ++t) {
    const Vec3d a = m.corner(t, 0), b = m.corner(t, 1), c = m.corner(t, 2);
    const Vec3d n2 = (b - a).cross(c - a);
    v += 0.5 * n2.norm() * a.dot(n2.normalized()) / 3.0;
  }
  return v;
}

// loadMesh(path) throws an InputError that names the file and whose message holds `needle`.
void expectInputError(const std::string& path, const std::string& needle) {
  try {
    loadMesh(path);
    ADD_FAILURE() << "no error for " << path;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.line()).find(path), std::string::npos) << e.line();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(Mesh, CubeMeasuresExactly) {
  const Mesh cube = unitCube(Vec3d(3, -2, 5));
  EXPECT_NEAR(cube.volume(), 1.0, 1e-12);
  EXPECT_NEAR(cube.area(), 6.0, 1e-12);
  const Aabb b = cube.bounds();
  EXPECT_EQ(b.min, Vec3d(3, -2, 5));
  EXPECT_EQ(b.max, Vec3d(4, -1, 6));
}

TEST(Mesh, IcosphereVolumeMatchesPolyhedron) {
  const Mesh s = icosphere(kIcoR, 3);
  ASSERT_EQ(s.size(), 1280u);
  ASSERT_EQ(s.vertices.size(), 642u);
  const double cone = coneVolume(s);
  EXPECT_NEAR(s.volume(), cone, 1e-12 * cone);
  // Inscribed in the sphere, and a level-3 icosphere misses it by about 1 %.
  const double sphere = 4.0 / 3.0 * kPi * kIcoR * kIcoR * kIcoR;
  EXPECT_LT(s.volume(), sphere);
  EXPECT_GT(s.volume(), 0.98 * sphere);
}

TEST(Mesh, BinaryAndAsciiStlLoadIdentically) {
  TempDir dir("mesh_test");
  for (const Mesh& src : {unitCube(), roundedToFloat(icosphere(kIcoR, 3))}) {
    writeAsciiStl(src, dir.file("a.stl"));
    writeBinaryStl(src, dir.file("b.stl"), "binary test");
    // Binary files whose header starts with "solid" exist in the wild (ktoolcav.stl).
    writeBinaryStl(src, dir.file("c.stl"), "solid but binary");
    const Mesh a = loadMesh(dir.file("a.stl"));
    const Mesh b = loadMesh(dir.file("b.stl"));
    const Mesh c = loadMesh(dir.file("c.stl"));
    ASSERT_EQ(a.vertices.size(), src.vertices.size());  // welded back to the shared vertices
    ASSERT_EQ(a.size(), src.size());
    for (const Mesh* m : {&b, &c}) {
      EXPECT_EQ(m->vertices.size(), a.vertices.size());
      EXPECT_EQ(m->size(), a.size());
      EXPECT_NEAR(m->volume(), a.volume(), 1e-9 * std::abs(a.volume()));
      EXPECT_NEAR(m->area(), a.area(), 1e-9 * a.area());
    }
    EXPECT_NEAR(a.volume(), src.volume(), 1e-9 * src.volume());
  }
  const Mesh ico = loadMesh(dir.file("a.stl"));  // the last one written
  EXPECT_NEAR(ico.volume(), coneVolume(roundedToFloat(icosphere(kIcoR, 3))), 1e-9 * ico.volume());
}

TEST(Mesh, BinaryStlWithTrailingBytesLoads) {
  TempDir dir("mesh_test");
  writeBinaryStl(unitCube(), dir.file("padded.stl"), "padded");
  std::ofstream(dir.file("padded.stl"), std::ios::binary | std::ios::app) << std::string(37, 'x');
  const Mesh m = loadMesh(dir.file("padded.stl"));
  EXPECT_EQ(m.size(), 12u);
  EXPECT_NEAR(m.volume(), 1.0, 1e-12);
}

TEST(Mesh, LoadedCubeIsExact) {
  TempDir dir("mesh_test");
  writeAsciiStl(unitCube(), dir.file("cube.stl"));
  const Mesh m = loadMesh(dir.file("cube.stl"));
  EXPECT_EQ(m.vertices.size(), 8u);
  EXPECT_EQ(m.size(), 12u);
  EXPECT_NEAR(m.volume(), 1.0, 1e-12);
  EXPECT_NEAR(m.area(), 6.0, 1e-12);
}

TEST(Mesh, ScaleIsApplied) {
  TempDir dir("mesh_test");
  writeBinaryStl(unitCube(), dir.file("cube.stl"), "inch cube");
  MeshLoadOptions o;
  o.scale = 25.4;
  const Mesh m = loadMesh(dir.file("cube.stl"), o);
  EXPECT_NEAR(m.volume(), 25.4 * 25.4 * 25.4, 1e-9);
  EXPECT_NEAR(m.bounds().max.x(), 25.4, 1e-12);
  o.scale = -1;
  EXPECT_THROW(loadMesh(dir.file("cube.stl"), o), InputError);
}

TEST(Mesh, SaveStlRoundTrips) {
  TempDir dir("mesh_test");
  const Mesh src = roundedToFloat(icosphere(kIcoR, 2));
  saveStl(src, dir.file("out.stl"));
  EXPECT_FALSE(std::filesystem::exists(dir.file("out.stl.tmp." + std::to_string(::getpid()))));
  EXPECT_EQ(std::filesystem::file_size(dir.file("out.stl")), 84u + 50u * src.size());
  const Mesh m = loadMesh(dir.file("out.stl"));
  EXPECT_EQ(m.vertices.size(), src.vertices.size());
  EXPECT_EQ(m.size(), src.size());
  EXPECT_NEAR(m.volume(), src.volume(), 1e-9 * src.volume());
  EXPECT_THROW(saveStl(src, dir.file("no/such/dir/out.stl")), InputError);
}

TEST(Mesh, ObjAndPlyLoad) {
  TempDir dir("mesh_test");
  const Mesh cube = unitCube();
  {
    std::ofstream obj(dir.file("cube.obj"));
    for (const auto& v : cube.vertices)
      obj << "v " << v.x() << " " << v.y() << " " << v.z() << "\n";
    // Quads, to exercise triangulation.
    obj << "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
  }
  {
    std::ofstream ply(dir.file("cube.ply"));
    ply << "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\n"
           "property float z\nelement face 12\nproperty list uchar int "
           "vertex_indices\nend_header\n";
    for (const auto& v : cube.vertices) ply << v.x() << " " << v.y() << " " << v.z() << "\n";
    for (const auto& t : cube.triangles) ply << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
  }
  for (const char* name : {"cube.obj", "cube.ply"}) {
    SCOPED_TRACE(name);
    const Mesh m = loadMesh(dir.file(name));
    EXPECT_EQ(m.vertices.size(), 8u);
    EXPECT_EQ(m.size(), 12u);
    EXPECT_NEAR(m.volume(), 1.0, 1e-12);
    EXPECT_NEAR(m.area(), 6.0, 1e-12);
  }
}

// Signed area of a triangulation about the polygon's normal axis z, and every triangle's sign.
double signedAreaZ(const std::vector<Vec3d>& c, const std::vector<Eigen::Vector3i>& tris,
                   bool* allPositive) {
  double a = 0;
  *allPositive = true;
  for (const auto& t : tris) {
    const double z = 0.5 * (c[t[1]] - c[t[0]]).cross(c[t[2]] - c[t[0]]).z();
    if (!(z > 0)) *allPositive = false;
    a += z;
  }
  return a;
}

TEST(Mesh, TriangulatePolygonHandlesNonConvexFaces) {
  // An L (area 3) and a comb with three teeth (area 5*1 + 3*1*1 = 8), counter-clockwise: a fan
  // from corner 0 would put triangles outside them (wrong sign or overlapping), ear clipping not.
  const std::vector<Vec3d> ell = {{0, 0, 0}, {2, 0, 0}, {2, 1, 0}, {1, 1, 0}, {1, 2, 0}, {0, 2, 0}};
  const std::vector<Vec3d> comb = {{0, 0, 0}, {5, 0, 0}, {5, 2, 0}, {4, 2, 0},
                                   {4, 1, 0}, {3, 1, 0}, {3, 2, 0}, {2, 2, 0},
                                   {2, 1, 0}, {1, 1, 0}, {1, 2, 0}, {0, 2, 0}};
  for (const auto& [poly, area] : {std::pair{ell, 3.0}, std::pair{comb, 8.0}}) {
    // Rotate the start corner so the reflex corners meet the fan's apex in every position.
    for (size_t r = 0; r < poly.size(); ++r) {
      std::vector<Vec3d> c(poly.begin() + r, poly.end());
      c.insert(c.end(), poly.begin(), poly.begin() + r);
      std::vector<Eigen::Vector3i> tris;
      triangulatePolygon(c, tris);
      ASSERT_EQ(tris.size(), c.size() - 2);
      bool positive = false;
      EXPECT_NEAR(signedAreaZ(c, tris, &positive), area, 1e-12);
      EXPECT_TRUE(positive) << "a triangle is inverted or flat, start " << r;
      double abs = 0;
      for (const auto& t : tris) abs += 0.5 * (c[t[1]] - c[t[0]]).cross(c[t[2]] - c[t[0]]).norm();
      EXPECT_NEAR(abs, area, 1e-12) << "triangles overlap, start " << r;
    }
  }
  // Clockwise in the projection (normal -z): the winding is kept, so every triangle is negative.
  std::vector<Vec3d> cw(ell.rbegin(), ell.rend());
  std::vector<Eigen::Vector3i> tris;
  triangulatePolygon(cw, tris);
  bool positive = true;
  EXPECT_NEAR(signedAreaZ(cw, tris, &positive), -3.0, 1e-12);
  // Fewer than three corners: nothing; collinear corners: a (degenerate) fan, not a hang.
  tris.clear();
  triangulatePolygon({{0, 0, 0}, {1, 0, 0}}, tris);
  EXPECT_TRUE(tris.empty());
  triangulatePolygon({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}}, tris);
  EXPECT_EQ(tris.size(), 2u);
}

TEST(Mesh, NonConvexObjFacesLoadWithTheirVolume) {
  // An L-shaped prism (L of area 3, height 2: volume 6, area 2*3 + 2*8 = 22) with the two L caps
  // as single hexagon faces and the sides as quads.
  TempDir dir("mesh_test");
  {
    std::ofstream obj(dir.file("ell.obj"));
    const double xy[6][2] = {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
    for (double z : {0.0, 2.0})
      for (const auto& p : xy) obj << "v " << p[0] << " " << p[1] << " " << z << "\n";
    obj << "f 6 5 4 3 2 1\nf 7 8 9 10 11 12\n";  // bottom faces -z (clockwise seen from +z)
    for (int i = 0; i < 6; ++i) {
      const int a = i + 1, b = (i + 1) % 6 + 1;
      obj << "f " << a << " " << b << " " << b + 6 << " " << a + 6 << "\n";
    }
  }
  const Mesh m = loadMesh(dir.file("ell.obj"));
  EXPECT_EQ(m.vertices.size(), 12u);
  EXPECT_EQ(m.size(), 2u * 4 + 6 * 2);
  EXPECT_NEAR(m.volume(), 6.0, 1e-12);
  EXPECT_NEAR(m.area(), 22.0, 1e-12);
}

TEST(Mesh, MalformedPlyFacesAreNotACrash) {
  // tools/fuzz (fuzz_mesh) found this: binary bytes inside an ASCII PLY face list made assimp
  // 5.2's Triangulate step abort; loading must either work or throw InputError.
  const std::string path = std::filesystem::path(VOXCAM_TEST_DATA).parent_path() / "bad_inputs" /
                           "inputs" / "fuzz_assimp_triangulate_abort.ply";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " absent";
  try {
    const Mesh m = loadMesh(path);
    EXPECT_GT(m.size(), 0u);
  } catch (const InputError&) {
  }
}

// precheckPly's header grammar: what exporters write (comments, obj_info, CRLF, sized type
// names, blank lines, trailing blanks) loads; a malformed header is an InputError naming its line
// (assimp 5.2 looped for ever on an unknown property type, found by tools/fuzz).
TEST(Mesh, PlyHeaderGrammar) {
  TempDir dir("mesh_ply_header");
  const Mesh cube = unitCube();
  const auto write = [&](const std::string& name, const std::string& header, const char* eol) {
    std::ofstream ply(dir.file(name), std::ios::binary);
    ply << header;
    for (const auto& v : cube.vertices) ply << v.x() << " " << v.y() << " " << v.z() << eol;
    for (const auto& t : cube.triangles) ply << "3 " << t[0] << " " << t[1] << " " << t[2] << eol;
    return dir.file(name);
  };
  const std::string good =
      "ply\r\nformat ascii 1.0\r\ncomment made by an exporter\r\nobj_info a b c\r\n\r\n"
      "element vertex 8  \r\nproperty float32 x\r\nproperty float32 y\r\nproperty double z\r\n"
      "element face 12\r\nproperty list uint8 int32 vertex_indices\r\nend_header\r\n";
  const Mesh m = loadMesh(write("good.ply", good, "\r\n"));
  EXPECT_EQ(m.size(), 12u);
  EXPECT_NEAR(m.volume(), 1.0, 1e-12);
  const std::string base =
      "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\n"
      "property float z\nelement face 12\nproperty list uchar int vertex_indices\nend_header\n";
  const std::pair<std::string, std::string> broken[] = {
      {"property float z", "property f^^loat z"},              // line 6: unknown type
      {"property list uchar int", "property list float int"},  // line 8: float count type
      {"element face 12", "element face twelve"},              // line 7: count not a number
      {"format ascii 1.0", "format text 1.0"},                 // line 2
      {"end_header", "end_header*0 0 0"},                      // line 9: text after it
      {"element vertex 8", "vertex 8"},                        // line 3: unknown keyword
      {"ply\n", "Ply\n"},                                     // line 1: the magic in another case
  };
  const int lineOf[] = {6, 8, 7, 2, 9, 3, 1};
  for (size_t k = 0; k < std::size(broken); ++k) {
    std::string h = base;
    h.replace(h.find(broken[k].first), broken[k].first.size(), broken[k].second);
    // PLY content is checked whatever its extension (assimp picks a reader by content too).
    const std::string path = write("bad" + std::to_string(k) + (k % 2 ? ".ply" : ".off"), h, "\n");
    expectInputError(path, "PLY header line " + std::to_string(lineOf[k]));
  }
}

// precheckPly's body check: an ASCII body must carry every value the header declares, as numbers,
// with list counts within the body; a binary body must hold the declared elements' smallest
// records. Refused as InputErrors naming the element (assimp 5.2 asked for 9.8 GB on a garbled
// face list, found by tools/fuzz); the well-formed cube still loads.
TEST(Mesh, PlyBodyMustMatchItsHeader) {
  TempDir dir("mesh_ply_body");
  const Mesh cube = unitCube();
  const std::string header =
      "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\n"
      "property float z\nelement face 12\nproperty list uchar int vertex_indices\nend_header\n";
  std::string body;
  for (const auto& v : cube.vertices)
    body +=
        std::to_string(v.x()) + " " + std::to_string(v.y()) + " " + std::to_string(v.z()) + "\n";
  for (const auto& t : cube.triangles)
    body += "3 " + std::to_string(t[0]) + " " + std::to_string(t[1]) + " " + std::to_string(t[2]) +
            "\n";
  const auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream ply(dir.file(name), std::ios::binary);
    ply << text;
    return dir.file(name);
  };
  EXPECT_EQ(loadMesh(write("good.ply", header + body)).size(), 12u);
  const size_t lastFace = body.rfind("3 ");
  const std::pair<std::string, std::string> broken[] = {
      {"long_list.ply", header + body.substr(0, lastFace) + "2111111106 0 1 2\n"},
      {"garbage.ply", header + body.substr(0, lastFace) + "3 0 \x01\x02 2\n"},
      {"truncated.ply", header + body.substr(0, lastFace)},
      {"many.ply", std::string(header).replace(header.find("face 12"), 7, "face 99999999") + body},
  };
  for (const auto& [name, text] : broken)
    expectInputError(write(name, text), "PLY body, element 'face'");
  // Binary: 12 faces of at least one byte each do not fit in 10 body bytes.
  const std::string bin =
      "ply\nformat binary_little_endian 1.0\nelement vertex 8\nproperty float x\n"
      "property float y\nproperty float z\nelement face 12\n"
      "property list uchar int vertex_indices\nend_header\n";
  expectInputError(write("short.ply", bin + std::string(10, '\0')),
                   "PLY header declares elements of at least 108 bytes");
}

// An OFF header's counts are checked against the file's size before assimp allocates for them:
// a cube loads (comments, a first count glued to the magic, no magic in a .off file), counts a
// file of its size cannot hold are refused by name, whatever the extension, magic prefix (COFF,
// NOFF, none in a .off file), control bytes or gluing (assimp reads "OFF8000" as 8000 vertices),
// and a count beyond 64 bits as well.
TEST(Mesh, OffCountsMustFitTheFile) {
  TempDir dir("mesh_off_counts");
  const Mesh cube = unitCube();
  const auto write = [&](const std::string& name, const std::string& header) {
    std::ofstream off(dir.file(name), std::ios::binary);
    off << header;
    for (const auto& v : cube.vertices) off << v.x() << " " << v.y() << " " << v.z() << "\n";
    for (const auto& t : cube.triangles) off << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
    return dir.file(name);
  };
  EXPECT_EQ(loadMesh(write("cube.off", "OFF\n# a comment\n8 12 0\n")).size(), 12u);
  EXPECT_EQ(loadMesh(write("cube_glued.off", "OFF8 12 0\n")).size(), 12u);
  EXPECT_EQ(loadMesh(write("cube_no_magic.off", "8 12 0\n")).size(), 12u);
  for (const auto& [name, header] : std::vector<std::pair<std::string, std::string>>{
           {"many_vertices.off", "OFF\n8000 12 0\n"},
           {"many_faces.off", "COFF\n8 1200 0\n"},
           {"huge.off", "OFF\n88888888888888888888888888 12 0\n"},
           {"named_obj.obj", "off 8 99999 0\n"},
           {"glued.off", std::string("\x03OFF8000 12 0\n")},
           {"glued_faces.off", "NOFF 8 1200+3 0\n"},
           {"no_magic.off", "8000 12 0\n"},
           {"comment_glued.off", "OFF8000# a comment\nx 12 0\n"}})
    expectInputError(write(name, header), "OFF header declares");
}

// A 3MF package is a zip; this writes one with stored (uncompressed) entries.
void writeStoredZip(const std::string& path,
                    const std::vector<std::pair<std::string, std::string>>& files) {
  auto crc32 = [](const std::string& d) {
    uint32_t c = 0xFFFFFFFFu;
    for (unsigned char b : d) {
      c ^= b;
      for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
    }
    return ~c;
  };
  std::string out, central;
  auto u16 = [](std::string& s, uint32_t v) { s += char(v & 0xFF), s += char((v >> 8) & 0xFF); };
  auto u32 = [&](std::string& s, uint32_t v) { u16(s, v & 0xFFFF), u16(s, v >> 16); };
  for (const auto& [name, data] : files) {
    const uint32_t crc = crc32(data), offset = static_cast<uint32_t>(out.size());
    const auto size = static_cast<uint32_t>(data.size());
    const auto nlen = static_cast<uint32_t>(name.size());
    u32(out, 0x04034b50), u16(out, 20), u16(out, 0), u16(out, 0), u16(out, 0), u16(out, 0);
    u32(out, crc), u32(out, size), u32(out, size), u16(out, nlen), u16(out, 0);
    out += name + data;
    u32(central, 0x02014b50), u16(central, 20), u16(central, 20), u16(central, 0);
    u16(central, 0), u16(central, 0), u16(central, 0), u32(central, crc), u32(central, size);
    u32(central, size), u16(central, nlen), u16(central, 0), u16(central, 0), u16(central, 0);
    u16(central, 0), u32(central, 0), u32(central, offset);
    central += name;
  }
  const auto cdOffset = static_cast<uint32_t>(out.size());
  out += central;
  u32(out, 0x06054b50), u16(out, 0), u16(out, 0), u16(out, uint32_t(files.size()));
  u16(out, uint32_t(files.size())), u32(out, uint32_t(central.size())), u32(out, cdOffset);
  u16(out, 0);
  std::ofstream(path, std::ios::binary).write(out.data(), static_cast<std::streamsize>(out.size()));
}

TEST(Mesh, ThreeMfLoadsWithoutApplyingItsUnit) {
  TempDir dir("mesh_test");
  const Mesh cube = unitCube();
  std::string model =
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<model unit=\"inch\" xml:lang=\"en-US\" "
      "xmlns=\"http://schemas.microsoft.com/3dmanufacturing/core/2015/02\">\n<resources><object "
      "id=\"1\" type=\"model\"><mesh><vertices>\n";
  for (const auto& v : cube.vertices) {
    model += "<vertex x=\"" + std::to_string(v.x()) + "\" y=\"" + std::to_string(v.y()) +
             "\" z=\"" + std::to_string(v.z()) + "\"/>\n";
  }
  model += "</vertices><triangles>\n";
  for (const auto& t : cube.triangles) {
    model += "<triangle v1=\"" + std::to_string(t[0]) + "\" v2=\"" + std::to_string(t[1]) +
             "\" v3=\"" + std::to_string(t[2]) + "\"/>\n";
  }
  model += "</triangles></mesh></object></resources><build><item objectid=\"1\"/></build></model>";
  const std::string types =
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<Types "
      "xmlns=\"http://schemas.openxmlformats.org/"
      "package/2006/content-types\"><Default Extension=\"rels\" ContentType=\"application/"
      "vnd.openxmlformats-package.relationships+xml\"/><Default Extension=\"model\" "
      "ContentType=\"application/vnd.ms-package.3dmanufacturing-3dmodel+xml\"/></Types>";
  const std::string rels =
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<Relationships xmlns=\"http://"
      "schemas.openxmlformats.org/package/2006/relationships\"><Relationship "
      "Target=\"/3D/3dmodel.model\" Id=\"rel0\" Type=\"http://schemas.microsoft.com/"
      "3dmanufacturing/2013/01/3dmodel\"/></Relationships>";
  writeStoredZip(
      dir.file("cube.3mf"),
      {{"[Content_Types].xml", types}, {"_rels/.rels", rels}, {"3D/3dmodel.model", model}});
  const Mesh m = loadMesh(dir.file("cube.3mf"));
  EXPECT_EQ(m.vertices.size(), 8u);
  EXPECT_EQ(m.size(), 12u);
  // The file says inch, but units are explicit in voxcam: the numbers are taken as mm.
  EXPECT_NEAR(m.volume(), 1.0, 1e-12);
  MeshLoadOptions inch;
  inch.scale = 25.4;
  EXPECT_NEAR(loadMesh(dir.file("cube.3mf"), inch).bounds().max.z(), 25.4, 1e-12);
}

TEST(Mesh, MergeVerticesWeldsWithinTolerance) {
  const Mesh cube = unitCube();
  // Unshare every corner (36 vertices); copies of one corner are jittered by jitter * (t % 3).
  auto soupOf = [&](double jitter) {
    Mesh soup;
    for (size_t t = 0; t < cube.size(); ++t) {
      Eigen::Vector3i f;
      for (int k = 0; k < 3; ++k) {
        f[k] = static_cast<int>(soup.vertices.size());
        soup.vertices.push_back(cube.corner(t, k) +
                                Vec3d::Constant(jitter * static_cast<double>(t % 3)));
      }
      soup.triangles.push_back(f);
    }
    return soup;
  };
  Mesh exact = soupOf(0);
  EXPECT_EQ(mergeVertices(exact, 0.0), 28u);
  EXPECT_EQ(exact.vertices.size(), 8u);
  EXPECT_NEAR(exact.volume(), 1.0, 1e-12);
  Mesh jittered = soupOf(1e-9);
  Mesh jitteredExact = jittered;
  EXPECT_LT(mergeVertices(jitteredExact, 0.0), 28u);  // exact welding keeps the jittered copies
  EXPECT_EQ(mergeVertices(jittered, 1e-6), 28u);
  EXPECT_EQ(jittered.vertices.size(), 8u);
  EXPECT_NEAR(jittered.volume(), 1.0, 1e-8);
  Mesh apart = soupOf(1e-3);
  mergeVertices(apart, 1e-6);  // jitter above tolerance: copies stay apart
  EXPECT_GT(apart.vertices.size(), 8u);
}

TEST(Mesh, BadInputIsAnInputError) {
  TempDir dir("mesh_test");
  expectInputError(dir.file("missing.stl"), "not found");
  std::ofstream(dir.file("empty.stl")).close();
  expectInputError(dir.file("empty.stl"), "empty");
  {
    std::ofstream g(dir.file("garbage.stl"), std::ios::binary);
    uint32_t x = 12345;
    for (int i = 0; i < 300; ++i) {
      x = x * 1103515245u + 12345u;
      g.put(static_cast<char>(x >> 16));
    }
  }
  expectInputError(dir.file("garbage.stl"), "");
  {
    std::ofstream g(dir.file("garbage.obj"));
    g << "this is not a mesh\n\x01\x02\x03 at all\n";
  }
  expectInputError(dir.file("garbage.obj"), "");
  writeBinaryStl(icosphere(1, 1), dir.file("truncated.stl"), "cut short", 20);
  expectInputError(dir.file("truncated.stl"), "truncated");
  writeBinaryStl(icosphere(1, 1), dir.file("short.stl"), "tiny", 80 * 50 + 10);
  expectInputError(dir.file("short.stl"), "truncated");
  writeAsciiStl(unitCube(), dir.file("nan.stl"), "nan");
  expectInputError(dir.file("nan.stl"), "non-finite");
  writeAsciiStl(unitCube(), dir.file("inf.stl"), "inf");
  expectInputError(dir.file("inf.stl"), "non-finite");
  {
    std::ofstream g(dir.file("points.obj"));
    g << "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2\n";
  }
  expectInputError(dir.file("points.obj"), "");
  writeBinaryStl(Mesh{}, dir.file("zero.stl"), "no triangles");
  expectInputError(dir.file("zero.stl"), "");
  std::filesystem::create_directories(dir.file("dir.stl"));
  expectInputError(dir.file("dir.stl"), "directory");
}

}  // namespace
}  // namespace voxcam
