#include "core/mesh.h"

#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <unistd.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string_view>
#include <system_error>
#include <unordered_map>
#include <vector>

#include "core/errors.h"
#include "core/file_io.h"
#include "core/parallel.h"

namespace voxcam {

namespace fs = std::filesystem;

namespace {
// Per fixed block of kBlock items on all threads, then the blocks in order: the same value for
// any thread count. Every plan and voxelization asks a million-triangle part for both.
constexpr size_t kBlock = 16384;
template <typename T, typename Block, typename Join>
T blockReduce(size_t n, T init, Block&& block, Join&& join) {
  const size_t nBlocks = (n + kBlock - 1) / kBlock;
  std::vector<T> part(nBlocks, init);
  parallelFor(int64_t(nBlocks), [&](int64_t b) {
    part[size_t(b)] = block(size_t(b) * kBlock, std::min(n, size_t(b + 1) * kBlock));
  }, 2);
  T r = init;
  for (const T& p : part) r = join(r, p);
  return r;
}
}  // namespace

Aabb Mesh::bounds() const {
  return blockReduce(
      vertices.size(), Aabb{},
      [&](size_t v0, size_t v1) {
        Aabb b;
        for (size_t v = v0; v < v1; ++v) b.extend(vertices[v]);
        return b;
      },
      [](Aabb a, const Aabb& b) {
        a.extend(b);
        return a;
      });
}

double Mesh::area() const {
  return blockReduce(
      triangles.size(), 0.0,
      [&](size_t t0, size_t t1) {
        double a = 0;
        for (size_t t = t0; t < t1; ++t)
          a += 0.5 * (corner(t, 1) - corner(t, 0)).cross(corner(t, 2) - corner(t, 0)).norm();
        return a;
      },
      [](double a, double b) { return a + b; });
}

double Mesh::volume() const {
  // Tetrahedra against the box centre rather than the origin: the same value for a closed mesh,
  // but without the cancellation of large coordinates far from the origin.
  if (triangles.empty()) return 0;
  const Vec3d o = bounds().center();
  double v = 0;
  for (size_t t = 0; t < triangles.size(); ++t) {
    const Vec3d a = corner(t, 0) - o, b = corner(t, 1) - o, c = corner(t, 2) - o;
    v += a.dot(b.cross(c));
  }
  return v / 6.0;
}

namespace {

std::string lowerExtension(const std::string& path) {
  std::string e = fs::path(path).extension().string();
  for (auto& ch : e) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return e;
}

// assimp 5.2's PLY reader loops for ever (seeking in place) on a header without `end_header`
// (fuzz_mesh finding), so a PLY header is checked here before assimp sees the file.
// The PLY header's grammar (Bourke's specification: format, element, property [list], comment,
// obj_info, end_header; the C type names and their sized aliases). assimp 5.2 loops for ever on
// some malformed headers (no end_header; a property type it does not know, found by tools/fuzz),
// so a header that is not well formed is refused here, naming its line.
// The file's first 64 KiB, where the PLY and OFF prechecks look for their headers.
std::string fileHead(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string head(64 * 1024, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<size_t>(in.gcount()));
  return head;
}

// A PLY header's elements, as precheckPly reads them.
struct PlyProperty {
  bool list = false;
  int countBytes = 0, itemBytes = 0;  // binary sizes (a scalar: itemBytes)
};
struct PlyElement {
  std::string name;
  unsigned long long count = 0;
  std::vector<PlyProperty> properties;
};

// The PLY types: name, bytes in a binary body, whether it is an integer (a list count must be).
struct PlyType {
  const char* name;
  int bytes;
  bool integer;
};
constexpr PlyType kPlyTypes[] = {
    {"char", 1, true},  {"uchar", 1, true},  {"short", 2, true},    {"ushort", 2, true},
    {"int", 4, true},   {"uint", 4, true},   {"float", 4, false},   {"double", 8, false},
    {"int8", 1, true},  {"uint8", 1, true},  {"int16", 2, true},    {"uint16", 2, true},
    {"int32", 4, true}, {"uint32", 4, true}, {"float32", 4, false}, {"float64", 8, false}};

const PlyType* plyType(const std::string& t) {
  for (const PlyType& k : kPlyTypes)
    if (t == k.name) return &k;
  return nullptr;
}

// The body against the header, before assimp allocates for what the header and the list counts
// declare (fuzz_mesh: a garbled face list asked for 9.8 GB from a 1 KB file): a binary body must
// hold the elements' smallest records; an ASCII body's tokens must be numbers, every list count
// must be a whole number within the tokens left, and every element's values must be there.
void checkPlyBody(const std::string& path, uintmax_t size, size_t bodyAt, bool ascii,
                  const std::vector<PlyElement>& elements, const SourceLocation& where) {
  const uintmax_t body = size > bodyAt ? size - bodyAt : 0;
  if (!ascii) {
    long double need = 0;
    for (const PlyElement& e : elements) {
      long double rec = 0;
      for (const PlyProperty& p : e.properties) rec += p.list ? p.countBytes : p.itemBytes;
      need += rec * (long double)e.count;
    }
    if (need > (long double)body)
      throw InputError("PLY header declares elements of at least " +
                           std::to_string((unsigned long long)std::min(need, 1e19L)) +
                           " bytes, more than the file's " + std::to_string(body) +
                           " body bytes hold",
                       where);
    return;
  }
  std::ifstream in(path, std::ios::binary);
  std::string text(static_cast<size_t>(body), '\0');
  in.seekg(std::streamoff(bodyAt));
  in.read(text.data(), std::streamsize(text.size()));
  text.resize(static_cast<size_t>(in.gcount()));
  const auto space = [](char c) {
    return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v';
  };
  size_t i = 0;
  // The next token, or false at the end of the body.
  const auto next = [&](std::string_view& t) {
    while (i < text.size() && space(text[i])) ++i;
    if (i >= text.size()) return false;
    const size_t j0 = i;
    while (i < text.size() && !space(text[i])) ++i;
    t = std::string_view(text).substr(j0, i - j0);
    return true;
  };
  const auto number = [](std::string_view t) {
    return !t.empty() && t.find_first_not_of("0123456789+-.eE") == std::string_view::npos &&
           t.find_first_of("0123456789") != std::string_view::npos;
  };
  const auto fail = [&](const PlyElement& e, unsigned long long k, const std::string& why) {
    throw InputError(
        "PLY body, element '" + e.name.substr(0, 40) + "' number " + std::to_string(k) + ": " + why,
        where);
  };
  // Every value takes at least two bytes (a digit and a separator): a count beyond that is
  // refused before the walk.
  for (const PlyElement& e : elements)
    if (!e.properties.empty() && e.count > body / 2 + 1)
      fail(e, 0,
           "the header declares " + std::to_string(e.count) + " of them, more than the body's " +
               std::to_string(body) + " bytes hold");
  for (const PlyElement& e : elements)
    for (unsigned long long k = 0; k < e.count; ++k)
      for (const PlyProperty& p : e.properties) {
        std::string_view t;
        if (!next(t)) fail(e, k, "the body ends before its values");
        if (!number(t)) fail(e, k, "a value is not a number");
        if (!p.list) continue;
        if (t.find_first_not_of("0123456789") != std::string_view::npos || t.size() > 9)
          fail(e, k, "a list count is not a whole number below 10^9");
        const unsigned long n = std::stoul(std::string(t));
        if (n > (text.size() - i) / 2 + 1) fail(e, k, "a list count beyond the body's end");
        for (unsigned long m = 0; m < n; ++m) {
          if (!next(t)) fail(e, k, "the body ends inside a list");
          if (!number(t)) fail(e, k, "a list value is not a number");
        }
      }
}

void precheckPly(const std::string& path, const std::string& head, uintmax_t size,
                 const SourceLocation& where) {
  // PLY content by its magic in any case ("Ply" too: assimp's reader took it and then looped for
  // ever on a garbled header, a fuzz finding), whatever the file's extension (assimp picks a
  // reader by content when the extension's declines). Line 1 must then be exactly "ply".
  const auto lower = [](char c) { return char(std::tolower(static_cast<unsigned char>(c))); };
  if (head.size() < 3 || lower(head[0]) != 'p' || lower(head[1]) != 'l' || lower(head[2]) != 'y')
    return;  // not PLY content: assimp reports the bad magic
  if (head.find("\nend_header") == std::string::npos)
    throw InputError("PLY header has no end_header line (within its first 64 KiB)", where);
  const auto isType = [](const std::string& t, bool integer) {
    const PlyType* k = plyType(t);
    return k && (!integer || k->integer);
  };
  const auto bad = [&](int line, const std::string& why) {
    throw InputError("PLY header line " + std::to_string(line) + ": " + why, where);
  };
  size_t at = 0;
  bool inElement = false, ascii = false;
  std::vector<PlyElement> elements;
  for (int line = 1; at < head.size(); ++line) {
    const size_t end = std::min(head.find('\n', at), head.size());
    std::string text = head.substr(at, end - at);
    at = end + 1;
    while (!text.empty() && (text.back() == '\r' || text.back() == ' ' || text.back() == '\t'))
      text.pop_back();
    std::vector<std::string> tok;
    for (size_t i = 0; i < text.size();) {
      while (i < text.size() && (text[i] == ' ' || text[i] == '\t')) ++i;
      size_t j = i;
      while (j < text.size() && text[j] != ' ' && text[j] != '\t') ++j;
      if (j > i) tok.push_back(text.substr(i, j - i));
      i = j;
    }
    if (line == 1) {
      if (tok.size() != 1 || tok[0] != "ply") bad(line, "expected 'ply'");
      continue;
    }
    if (tok.empty()) continue;  // a blank line carries nothing
    const std::string& k = tok[0];
    if (k == "comment" || k == "obj_info") continue;
    if (k == "end_header") {
      if (tok.size() != 1) bad(line, "text after end_header");
      checkPlyBody(path, size, at, ascii, elements, where);
      return;
    }
    if (k == "format") {
      if (tok.size() != 3 ||
          (tok[1] != "ascii" && tok[1] != "binary_little_endian" && tok[1] != "binary_big_endian"))
        bad(line, "expected 'format ascii|binary_little_endian|binary_big_endian VERSION'");
      ascii = tok[1] == "ascii";
    } else if (k == "element") {
      if (tok.size() != 3 || tok[2].empty() || tok[2].size() > 12 ||
          tok[2].find_first_not_of("0123456789") != std::string::npos)
        bad(line, "expected 'element NAME COUNT'");
      inElement = true;
      elements.push_back({tok[1], std::stoull(tok[2]), {}});
    } else if (k == "property") {
      if (!inElement) bad(line, "property before any element");
      const bool list = tok.size() >= 2 && tok[1] == "list";
      if (list ? (tok.size() != 5 || !isType(tok[2], true) || !isType(tok[3], false))
               : (tok.size() != 3 || !isType(tok[1], false)))
        bad(line,
            "expected 'property TYPE NAME' or 'property list COUNT_TYPE TYPE NAME' with a "
            "PLY type (char, uchar, short, ushort, int, uint, float, double or a sized name)");
      PlyProperty prop;
      prop.list = list;
      prop.countBytes = list ? plyType(tok[2])->bytes : 0;
      prop.itemBytes = plyType(list ? tok[3] : tok[1])->bytes;
      elements.back().properties.push_back(prop);
    } else {
      std::string shown = k.substr(0, 40);  // printable, one line
      for (char& c : shown)
        if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) c = '?';
      bad(line, "unknown keyword '" + shown + "'");
    }
  }
}

uint32_t readLe32(const unsigned char* p) {
  return uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) | (uint32_t(p[3]) << 24);
}

// OFF content (a first token such as OFF, COFF, NOFF, STOFF in any case) whose header declares
// more vertices or faces than a file of its size can hold: assimp allocates for the declared
// counts first (a fuzz finding asked for 5.7 GB from a 192-byte file). A vertex takes at least
// 6 bytes ("0 0 0\n", 24 in binary OFF) and a face at least 8 ("3 0 1 2\n"), so larger counts
// are refused before assimp sees them.
// offExtension: the file is named .off, so assimp reads it as OFF even without the magic (the
// format allows the counts first; a fuzz finding asked for 24.7 GB that way).
void precheckOff(const std::string& head, uintmax_t size, bool offExtension,
                 const SourceLocation& where) {
  // Tokens split at spaces and at control bytes too, a '#' anywhere starting a comment (erring
  // towards checking).
  const auto sep = [](char c) { return static_cast<unsigned char>(c) <= 0x20 || c == '#'; };
  std::vector<std::string> tok;
  for (size_t i = 0; i < head.size() && tok.size() < 3;) {
    const char c = head[i];
    if (c == '#') {
      while (i < head.size() && head[i] != '\n') ++i;
    } else if (sep(c)) {
      ++i;
    } else {
      size_t j = i;
      while (j < head.size() && !sep(head[j])) ++j;
      tok.push_back(head.substr(i, j - i));
      i = j;
    }
  }
  if (tok.empty()) return;
  std::string magic = tok[0];
  for (char& c : magic) c = char(std::tolower(static_cast<unsigned char>(c)));
  // The magic: "off" after at most a few letters of ST, C, N, 4, n; the first count may follow
  // it without a space ("OFF8 12 0"), as assimp reads the counts straight after the magic.
  const size_t at = magic.find("off");
  std::vector<std::string> counts;
  if (at != std::string::npos && at <= 6) {
    if (magic.size() > at + 3) counts.push_back(tok[0].substr(at + 3));
    for (size_t k = 1; k < tok.size() && counts.size() < 2; ++k) counts.push_back(tok[k]);
  } else if (offExtension) {
    for (size_t k = 0; k < tok.size() && counts.size() < 2; ++k) counts.push_back(tok[k]);
  } else {
    return;  // not OFF content
  }
  if (counts.size() < 2) return;
  // A count is the token's leading digits, as assimp's strtoul10 reads it ("3+3" is 3); none:
  // not a count.
  const auto digits = [](const std::string& t) {
    return t.substr(0, t.find_first_not_of("0123456789"));
  };
  const std::string dv = digits(counts[0]), df = digits(counts[1]);
  const auto value = [](const std::string& d) {  // beyond 64 bits: as large as it gets
    return d.size() > 19 ? ~0ull : std::stoull(d);
  };
  // Each count that reads as one is checked (assimp reads on past a malformed second one); the
  // message shows at most 24 digits, "?" for a token that is no count.
  const auto shown = [](const std::string& d) {
    return d.empty() ? std::string("?") : d.substr(0, 24);
  };
  if ((!dv.empty() && value(dv) > size / 6) || (!df.empty() && value(df) > size / 8))
    throw InputError("OFF header declares " + shown(dv) + " vertices and " + shown(df) +
                         " faces, more than a file of " + std::to_string(size) + " bytes holds",
                     where);
}

// assimp decides binary vs ASCII STL by the exact size "84 + 50 n". Check the declared triangle
// count here so a truncated binary file is refused with a clear message; returns the byte count
// to hand to assimp when a binary file carries trailing bytes (0: the whole file).
uintmax_t precheckStl(const std::string& path, uintmax_t size) {
  std::ifstream in(path, std::ios::binary);
  unsigned char head[84] = {};
  in.read(reinterpret_cast<char*>(head), 84);
  const size_t got = static_cast<size_t>(in.gcount());
  const bool solid = got >= 5 && std::memcmp(head, "solid", 5) == 0;
  if (got >= 84) {
    const uint64_t n = readLe32(head + 80);
    const uint64_t need = 84 + 50 * n;
    if (need == size) return 0;  // binary, possibly with a "solid" header
    if (solid) return 0;         // ASCII
    if (size < need) {
      throw InputError("truncated binary STL: header declares " + std::to_string(n) +
                           " triangles (" + std::to_string(need) + " bytes), file has " +
                           std::to_string(size) + " bytes",
                       SourceLocation{path});
    }
    return need;  // binary with trailing bytes (some exporters pad): read the declared ones
  }
  if (!solid) {
    throw InputError(
        "truncated binary STL: " + std::to_string(size) + " bytes, shorter than the 84-byte header",
        SourceLocation{path});
  }
  return 0;
}

// Ear clipping is O(n^2) per polygon and worse on adversarial input; polygons larger than this
// (no real CAD exporter writes them) are fan-triangulated instead, which is right when convex.
constexpr size_t kEarClipMaxCorners = 512;

double cross2(const Vec2d& o, const Vec2d& a, const Vec2d& b) {
  return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
}

}  // namespace

void triangulatePolygon(const std::vector<Vec3d>& corners, std::vector<Eigen::Vector3i>& out) {
  const size_t n = corners.size();
  if (n < 3) return;
  auto fan = [&] {
    for (size_t i = 1; i + 1 < n; ++i)
      out.emplace_back(0, static_cast<int>(i), static_cast<int>(i + 1));
  };
  if (n == 3 || n > kEarClipMaxCorners) return fan();
  // Newell's normal: robust for non-planar and non-convex polygons; its sign carries the winding.
  Vec3d normal = Vec3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    const Vec3d& a = corners[i];
    const Vec3d& b = corners[(i + 1) % n];
    normal += Vec3d((a.y() - b.y()) * (a.z() + b.z()), (a.z() - b.z()) * (a.x() + b.x()),
                    (a.x() - b.x()) * (a.y() + b.y()));
  }
  if (!normal.allFinite() || normal.squaredNorm() == 0) return fan();  // degenerate: reported
  // Project on the plane of the largest normal component, flipped so the polygon turns
  // counter-clockwise in 2D; convex corners then have a positive cross product.
  int axis = 0;
  normal.cwiseAbs().maxCoeff(&axis);
  const int u = (axis + 1) % 3, v = (axis + 2) % 3;
  const double flip = normal[axis] > 0 ? 1.0 : -1.0;
  std::vector<Vec2d> p(n);
  for (size_t i = 0; i < n; ++i) p[i] = Vec2d(corners[i][u], flip * corners[i][v]);

  std::vector<int> ring(n);
  for (size_t i = 0; i < n; ++i) ring[i] = static_cast<int>(i);
  const size_t before = out.size();
  while (ring.size() > 3) {
    const size_t m = ring.size();
    bool clipped = false;
    for (size_t i = 0; i < m && !clipped; ++i) {
      const int ia = ring[(i + m - 1) % m], ib = ring[i], ic = ring[(i + 1) % m];
      const Vec2d &a = p[ia], &b = p[ib], &c = p[ic];
      if (cross2(a, b, c) <= 0) continue;  // reflex or flat corner: not an ear
      bool empty = true;
      for (size_t j = 0; j < m && empty; ++j) {
        const int k = ring[j];
        if (k == ia || k == ib || k == ic) continue;
        const Vec2d& q = p[k];
        if (q == a || q == b || q == c) continue;  // a repeated corner does not block the ear
        empty = !(cross2(a, b, q) >= 0 && cross2(b, c, q) >= 0 && cross2(c, a, q) >= 0);
      }
      if (!empty) continue;
      out.emplace_back(ia, ib, ic);
      ring.erase(ring.begin() + static_cast<std::ptrdiff_t>(i));
      clipped = true;
    }
    if (!clipped) {
      // Self-intersecting or collinear remainder: no ear left. Fall back to a fan over the whole
      // polygon so the face's area is still covered; the mesh checks report what is wrong.
      out.resize(before);
      return fan();
    }
  }
  out.emplace_back(ring[0], ring[1], ring[2]);
}

Mesh loadMesh(const std::string& path, const MeshLoadOptions& opts) {
  const SourceLocation where{path};
  if (!std::isfinite(opts.scale) || opts.scale <= 0) {
    throw InputError("mesh scale must be a positive number, got " + std::to_string(opts.scale),
                     where);
  }
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw InputError("mesh file not found", where);
  if (fs::is_directory(st)) throw InputError("mesh path is a directory, not a file", where);
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) throw InputError("cannot open mesh file", where);
  }
  const uintmax_t size = fs::file_size(path, ec);
  if (ec) throw InputError("cannot read mesh file size: " + ec.message(), where);
  if (size == 0) throw InputError("mesh file is empty", where);

  const std::string ext = lowerExtension(path);
  const uintmax_t stlBytes = ext == ".stl" ? precheckStl(path, size) : 0;
  // By content (it returns at once on anything but a PLY magic), except for STL: a binary STL's
  // free 80-byte header may start with anything, and STL goes to assimp's STL reader.
  if (ext != ".stl") {
    const std::string head = fileHead(path);
    precheckPly(path, head, size, where);
    precheckOff(head, size, ext == ".off", where);
  }

  Assimp::Importer importer;
  // Only positions matter: skip normals, colours, UVs so that JoinIdenticalVertices joins by
  // position and the import stays light.
  importer.SetPropertyInteger(
      AI_CONFIG_PP_RVC_FLAGS,
      aiComponent_NORMALS | aiComponent_TANGENTS_AND_BITANGENTS | aiComponent_COLORS |
          aiComponent_TEXCOORDS | aiComponent_BONEWEIGHTS | aiComponent_ANIMATIONS |
          aiComponent_TEXTURES | aiComponent_LIGHTS | aiComponent_CAMERAS | aiComponent_MATERIALS);
  // No aiProcess_Triangulate: assimp 5.2 aborts (ai_assert) in it on malformed PLY faces, so
  // polygons are triangulated below. ValidateDataStructure stays: it reports, not asserts.
  const unsigned flags = aiProcess_RemoveComponent | aiProcess_JoinIdenticalVertices |
                         aiProcess_PreTransformVertices | aiProcess_ValidateDataStructure;
  const aiScene* scene = nullptr;
  if (stlBytes > 0) {
    std::string bytes(static_cast<size_t>(stlBytes), '\0');
    std::ifstream in(path, std::ios::binary);
    in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!in) throw InputError("cannot read mesh file", where);
    scene = importer.ReadFileFromMemory(bytes.data(), bytes.size(), flags, "stl");
  } else {
    scene = importer.ReadFile(path, flags);
  }
  if (!scene) {
    std::string msg = importer.GetErrorString();
    throw InputError("cannot read mesh" + (msg.empty() ? std::string() : ": " + msg), where);
  }

  Mesh mesh;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* am = scene->mMeshes[m];
    if (!am || !am->mVertices) continue;
    const int base = static_cast<int>(mesh.vertices.size());
    for (unsigned i = 0; i < am->mNumVertices; ++i) {
      const aiVector3D& v = am->mVertices[i];
      const Vec3d p(v.x, v.y, v.z);
      if (!p.allFinite()) {
        throw InputError("mesh has a non-finite vertex coordinate (NaN or Inf), vertex " +
                             std::to_string(mesh.vertices.size()),
                         where);
      }
      mesh.vertices.push_back(p * opts.scale);
    }
    if (!am->mFaces) continue;
    std::vector<Vec3d> corners;
    std::vector<Eigen::Vector3i> local;
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& face = am->mFaces[f];
      if (face.mNumIndices < 3 || !face.mIndices) continue;  // points and lines carry no surface
      corners.clear();
      for (unsigned k = 0; k < face.mNumIndices; ++k) {
        if (face.mIndices[k] >= am->mNumVertices) {
          throw InputError("mesh face " + std::to_string(f) + " refers to a missing vertex", where);
        }
        corners.push_back(mesh.vertices[base + face.mIndices[k]]);
      }
      local.clear();
      triangulatePolygon(corners, local);
      for (const auto& t : local) {
        mesh.triangles.emplace_back(base + static_cast<int>(face.mIndices[t[0]]),
                                    base + static_cast<int>(face.mIndices[t[1]]),
                                    base + static_cast<int>(face.mIndices[t[2]]));
      }
    }
  }
  if (mesh.triangles.empty()) throw InputError("mesh has no triangles", where);
  mergeVertices(mesh, opts.mergeTolerance);
  return mesh;
}

void saveStl(const Mesh& mesh, const std::string& path) {
  writeFileAtomic(
      path,
      [&](std::ostream& out) {
        char header[80] = {};
        std::snprintf(header, sizeof header, "binary STL written by voxcam");
        out.write(header, 80);
        const uint32_t n = static_cast<uint32_t>(mesh.triangles.size());
        const unsigned char nb[4] = {
            static_cast<unsigned char>(n), static_cast<unsigned char>(n >> 8),
            static_cast<unsigned char>(n >> 16), static_cast<unsigned char>(n >> 24)};
        out.write(reinterpret_cast<const char*>(nb), 4);
        std::vector<char> rec(50);
        auto put = [&](size_t& at, float f) {
          std::memcpy(rec.data() + at, &f, 4);  // STL is little-endian, as is every target we build
          at += 4;
        };
        for (size_t t = 0; t < mesh.triangles.size(); ++t) {
          const Vec3d a = mesh.corner(t, 0), b = mesh.corner(t, 1), c = mesh.corner(t, 2);
          Vec3d nrm = (b - a).cross(c - a);
          const double len = nrm.norm();
          nrm = len > 0 ? Vec3d(nrm / len) : Vec3d::Zero();
          size_t at = 0;
          for (int k = 0; k < 3; ++k) put(at, static_cast<float>(nrm[k]));
          for (const Vec3d* p : {&a, &b, &c}) {
            for (int k = 0; k < 3; ++k) put(at, static_cast<float>((*p)[k]));
          }
          rec[48] = rec[49] = 0;
          out.write(rec.data(), 50);
        }
      },
      "mesh file");
}

size_t mergeVertices(Mesh& mesh, double tol) {
  const size_t n = mesh.vertices.size();
  std::vector<int> remap(n, -1);
  std::vector<Vec3d> kept;
  kept.reserve(n);
  if (!(tol > 0)) {
    // Exact welding only: hash the coordinates' bit patterns.
    struct KeyHash {
      size_t operator()(const Vec3d& p) const {
        size_t h = 0;
        for (int k = 0; k < 3; ++k) {
          const double c = p[k] == 0 ? 0.0 : p[k];  // -0 == +0
          uint64_t bits;
          std::memcpy(&bits, &c, 8);
          h = h * 0x9E3779B97F4A7C15ull + (bits ^ (bits >> 29));
        }
        return h;
      }
    };
    struct KeyEq {
      bool operator()(const Vec3d& a, const Vec3d& b) const { return a == b; }
    };
    std::unordered_map<Vec3d, int, KeyHash, KeyEq> seen;
    seen.reserve(n);
    for (size_t i = 0; i < n; ++i) {
      auto [it, fresh] = seen.emplace(mesh.vertices[i], static_cast<int>(kept.size()));
      if (fresh) kept.push_back(mesh.vertices[i]);
      remap[i] = it->second;
    }
  } else {
    // Grid hashing with cell = tol: any vertex within tol of a kept one lies in one of the 27
    // cells around it. The first vertex met becomes the representative (deterministic).
    auto cellOf = [&](const Vec3d& p) {
      Eigen::Matrix<int64_t, 3, 1> c;
      for (int k = 0; k < 3; ++k) {
        const double q = std::floor(p[k] / tol);
        c[k] = static_cast<int64_t>(std::clamp(q, -1e15, 1e15));
      }
      return c;
    };
    auto key = [](int64_t x, int64_t y, int64_t z) {
      uint64_t h = static_cast<uint64_t>(x) * 0x9E3779B97F4A7C15ull;
      h ^= static_cast<uint64_t>(y) * 0xC2B2AE3D27D4EB4Full + (h << 6) + (h >> 2);
      h ^= static_cast<uint64_t>(z) * 0x165667B19E3779F9ull + (h << 6) + (h >> 2);
      return h;
    };
    std::unordered_multimap<uint64_t, int> grid;
    grid.reserve(n);
    const double tol2 = tol * tol;
    for (size_t i = 0; i < n; ++i) {
      const Vec3d& p = mesh.vertices[i];
      const auto c = cellOf(p);
      int found = -1;
      for (int dx = -1; dx <= 1 && found < 0; ++dx) {
        for (int dy = -1; dy <= 1 && found < 0; ++dy) {
          for (int dz = -1; dz <= 1 && found < 0; ++dz) {
            auto range = grid.equal_range(key(c[0] + dx, c[1] + dy, c[2] + dz));
            for (auto it = range.first; it != range.second; ++it) {
              if ((kept[it->second] - p).squaredNorm() <= tol2) {
                found = it->second;
                break;
              }
            }
          }
        }
      }
      if (found < 0) {
        found = static_cast<int>(kept.size());
        kept.push_back(p);
        grid.emplace(key(c[0], c[1], c[2]), found);
      }
      remap[i] = found;
    }
  }
  // Drop vertices no triangle uses, keeping first-use order stable.
  std::vector<int> used(kept.size(), -1);
  std::vector<Vec3d> out;
  out.reserve(kept.size());
  for (auto& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) {
      if (t[k] < 0 || static_cast<size_t>(t[k]) >= n) {
        throw InternalError("mergeVertices: triangle index out of range");
      }
      int& u = used[remap[t[k]]];
      if (u < 0) {
        u = static_cast<int>(out.size());
        out.push_back(kept[remap[t[k]]]);
      }
      t[k] = u;
    }
  }
  mesh.vertices = std::move(out);
  return n - mesh.vertices.size();
}

}  // namespace voxcam
