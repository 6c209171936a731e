#include "simulator/stock_io.h"

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "core/errors.h"
#include "core/file_io.h"
#include "core/marching_cubes.h"

namespace voxcam::simulator {

namespace {

constexpr char kMagic[8] = {'V', 'X', 'C', 'S', 'T', 'K', '0', '1'};
constexpr uint32_t kVersion = 1;
constexpr uint32_t kFlagRle = 1, kFlagMoves = 2;
constexpr int kBV = detail::kBV;

template <typename T>
void put(std::string& out, const T& v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof(T));
}

template <typename T>
void putRle(std::string& out, const T* data, size_t n, T maxRun) {
  size_t i = 0;
  while (i < n) {
    size_t j = i + 1;
    while (j < n && data[j] == data[i] && T(j - i) < maxRun) ++j;
    put(out, T(j - i));
    put(out, data[i]);
    i = j;
  }
}

class Reader {
 public:
  Reader(const std::string& data, const std::string& path) : d_(data), path_(path) {}
  template <typename T>
  T get() {
    if (pos_ + sizeof(T) > d_.size()) fail("truncated");
    T v;
    std::memcpy(&v, d_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  template <typename T>
  void getRaw(T* out, size_t n) {
    if (pos_ + n * sizeof(T) > d_.size()) fail("truncated");
    std::memcpy(out, d_.data() + pos_, n * sizeof(T));
    pos_ += n * sizeof(T);
  }
  template <typename T>
  void getRle(T* out, size_t n) {
    size_t i = 0;
    while (i < n) {
      const T run = get<T>(), v = get<T>();
      if (run == 0 || i + size_t(run) > n) fail("bad run length");
      std::fill_n(out + i, size_t(run), v);
      i += size_t(run);
    }
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError("stock file is " + what, path_);
  }
  bool atEnd() const { return pos_ == d_.size(); }

 private:
  const std::string& d_;
  std::string path_;
  size_t pos_ = 0;
};

void writeAtomically(const std::string& path, const std::string& bytes) {
  writeFileAtomic(path, bytes.data(), bytes.size(), "stock file");
}

}  // namespace

void saveStock(const Stock& s, const std::string& path, bool compress) {
  const StockSpec& sp = s.spec();
  std::vector<uint32_t> table = s.table();
  std::vector<uint32_t> order;  // pool slot of each stored brick
  for (uint32_t& t : table)
    if (t >= 2) {
      order.push_back(t - 2);
      t = uint32_t(order.size() + 1);
    }
  std::string out;
  out.append(kMagic, 8);
  put(out, kVersion);
  put(out, uint32_t((compress ? kFlagRle : 0) | kFlagMoves));
  for (int a = 0; a < 3; ++a) put(out, sp.origin[a]);
  put(out, sp.voxel);
  put(out, sp.rampVoxels);
  for (int a = 0; a < 3; ++a) put(out, int32_t(sp.dims[a]));
  const Aabb mb = s.materialBounds();
  for (int a = 0; a < 3; ++a) put(out, mb.min[a]);
  for (int a = 0; a < 3; ++a) put(out, mb.max[a]);
  put(out, s.materialRadius());
  put(out, uint64_t(table.size()));
  put(out, uint64_t(order.size()));
  out.append(reinterpret_cast<const char*>(table.data()), table.size() * sizeof(uint32_t));
  std::vector<uint8_t> bytes(order.size() * kBV);
  std::vector<uint32_t> moves(order.size() * kBV);
  for (size_t n = 0; n < order.size(); ++n) {
    std::memcpy(bytes.data() + n * kBV, s.pool().data() + size_t(order[n]) * kBV, kBV);
    std::memcpy(moves.data() + n * kBV, s.movePool().data() + size_t(order[n]) * kBV,
                kBV * sizeof(uint32_t));
  }
  if (compress) {
    putRle<uint8_t>(out, bytes.data(), bytes.size(), 255);
    putRle<uint32_t>(out, moves.data(), moves.size(), 0xffffffffu);
  } else {
    out.append(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    out.append(reinterpret_cast<const char*>(moves.data()), moves.size() * sizeof(uint32_t));
  }
  writeAtomically(path, out);
}

Stock loadStock(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError("cannot open stock file", path);
  const std::string data((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  Reader r(data, path);
  char magic[8];
  r.getRaw(magic, 8);
  if (std::memcmp(magic, kMagic, 8) != 0) r.fail("not a voxcam stock (bad magic)");
  if (r.get<uint32_t>() != kVersion) r.fail("of an unknown version");
  const uint32_t flags = r.get<uint32_t>();
  StockSpec sp;
  for (int a = 0; a < 3; ++a) sp.origin[a] = r.get<double>();
  sp.voxel = r.get<double>();
  sp.rampVoxels = r.get<double>();
  for (int a = 0; a < 3; ++a) sp.dims[a] = r.get<int32_t>();
  Aabb mb;
  for (int a = 0; a < 3; ++a) mb.min[a] = r.get<double>();
  for (int a = 0; a < 3; ++a) mb.max[a] = r.get<double>();
  const double mr = r.get<double>();
  if (!(sp.voxel > 0) || !(sp.rampVoxels > 0) || (sp.dims.array() <= 0).any())
    r.fail("corrupt (bad grid)");
  const uint64_t nt = r.get<uint64_t>(), nbk = r.get<uint64_t>();
  const Vec3i bd = sp.brickDims();
  if (nt != uint64_t(bd.x()) * bd.y() * bd.z() || nbk > nt) r.fail("corrupt (bad counts)");
  if (data.size() < nt * 4) r.fail("truncated");
  Stock s(sp, false);
  s.setMaterialBounds(mb);
  s.setMaterialRadius(mr);
  r.getRaw(s.tableMut().data(), size_t(nt));
  for (uint32_t t : s.table())
    if (t >= 2 + nbk) r.fail("corrupt (brick index)");
  s.poolMut().assign(size_t(nbk) * kBV, 0);
  s.movePoolMut().assign(size_t(nbk) * kBV, kNoMove);
  if (flags & kFlagRle) {
    r.getRle<uint8_t>(s.poolMut().data(), s.pool().size());
    if (flags & kFlagMoves) r.getRle<uint32_t>(s.movePoolMut().data(), s.movePool().size());
  } else {
    r.getRaw(s.poolMut().data(), s.pool().size());
    if (flags & kFlagMoves) r.getRaw(s.movePoolMut().data(), s.movePool().size());
  }
  if (!r.atEnd()) r.fail("corrupt (trailing data)");
  s.rebuildFreeList();
  return s;
}

size_t exportStl(const Stock& stock, const std::string& path) {
  const Mesh m = marchingCubes(stock.view());
  std::string out(80, '\0');
  const char* head = "voxcam cut stock";
  std::memcpy(out.data(), head, std::strlen(head));
  put(out, uint32_t(m.triangles.size()));
  out.reserve(out.size() + m.triangles.size() * 50);
  for (const auto& t : m.triangles) {
    const Vec3d a = m.vertices[size_t(t[0])], b = m.vertices[size_t(t[1])],
                c = m.vertices[size_t(t[2])];
    Vec3d n = (b - a).cross(c - a);
    const double l = n.norm();
    if (l > 0) n /= l;
    for (int q = 0; q < 3; ++q) put(out, float(n[q]));
    for (const Vec3d* p : {&a, &b, &c})
      for (int q = 0; q < 3; ++q) put(out, float((*p)[q]));
    put(out, uint16_t(0));
  }
  writeAtomically(path, out);
  return m.triangles.size();
}

size_t exportPly(const Stock& stock, const std::string& path) {
  const Mesh m = marchingCubes(stock.view());
  std::string out = "ply\nformat binary_little_endian 1.0\ncomment voxcam cut stock\nelement vertex " +
                    std::to_string(m.vertices.size()) +
                    "\nproperty float x\nproperty float y\nproperty float z\nelement face " +
                    std::to_string(m.triangles.size()) +
                    "\nproperty list uchar int vertex_indices\nend_header\n";
  for (const Vec3d& v : m.vertices)
    for (int q = 0; q < 3; ++q) put(out, float(v[q]));
  for (const auto& t : m.triangles) {
    put(out, uint8_t(3));
    for (int q = 0; q < 3; ++q) put(out, int32_t(t[q]));
  }
  writeAtomically(path, out);
  return m.triangles.size();
}

}  // namespace voxcam::simulator
