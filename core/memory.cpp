#include "core/memory.h"

#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <mutex>
#include <new>
#include <utility>
#include <vector>

#include "core/errors.h"

namespace voxcam {

namespace {

// 0 = not set: the default share of physical RAM applies.
std::atomic<size_t> gBudget{0};
constexpr double kDefaultShare = 0.6;

// cgroup v2 / v1 limit of this process's container, 0 when none. A container's limit is the
// memory that really exists for us, so the budget follows it rather than the host's RAM.
size_t cgroupLimitBytes() {
  for (const char* path :
       {"/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"}) {
    std::ifstream f(path);
    std::string s;
    if (!(f >> s) || s == "max") continue;
    char* end = nullptr;
    const unsigned long long v = std::strtoull(s.c_str(), &end, 10);
    if (end && *end == '\0' && v > 0 && v < (1ull << 62)) return size_t(v);
  }
  return 0;
}

}  // namespace

size_t physicalMemoryBytes() {
  static const size_t bytes = [] {
    const long pages = sysconf(_SC_PHYS_PAGES);
    const long page = sysconf(_SC_PAGE_SIZE);
    size_t phys = (pages > 0 && page > 0) ? size_t(pages) * size_t(page) : 0;
    const size_t cg = cgroupLimitBytes();
    if (cg > 0 && (phys == 0 || cg < phys)) phys = cg;
    return phys;
  }();
  return bytes;
}

size_t memoryBudget() {
  const size_t b = gBudget.load(std::memory_order_relaxed);
  if (b > 0) return b;
  const size_t phys = physicalMemoryBytes();
  if (phys == 0) return std::numeric_limits<size_t>::max();  // unknown machine: no refusal
  return size_t(kDefaultShare * double(phys));
}

void setMemoryBudget(size_t bytes) { gBudget.store(bytes, std::memory_order_relaxed); }

size_t parseByteSize(const std::string& s) {
  auto bad = [&](const char* why) {
    return UsageError("invalid byte size '" + s + "': " + why +
                      " (expected e.g. 800000000, 512M, 4G, 1.5GiB)");
  };
  size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
  const std::string t = s.substr(a, b - a);
  if (t.empty()) throw bad("empty");
  // Number: digits with an optional fraction; no sign, no exponent, no hex (strtod would take
  // them).
  size_t i = 0;
  bool digits = false;
  while (i < t.size() && std::isdigit(static_cast<unsigned char>(t[i]))) ++i, digits = true;
  if (i < t.size() && t[i] == '.') {
    ++i;
    while (i < t.size() && std::isdigit(static_cast<unsigned char>(t[i]))) ++i, digits = true;
  }
  if (!digits) throw bad("no number");
  const double number = std::strtod(t.substr(0, i).c_str(), nullptr);
  while (i < t.size() && std::isspace(static_cast<unsigned char>(t[i]))) ++i;  // "4 G"
  std::string unit;
  for (size_t k = i; k < t.size(); ++k) {
    if (std::isspace(static_cast<unsigned char>(t[k]))) throw bad("unknown unit");
    unit += char(std::tolower(static_cast<unsigned char>(t[k])));
  }
  // Binary multiples for every spelling (k, kb, kib all mean 1024), as memory limits usually are.
  double mult = 0;
  if (unit.empty() || unit == "b")
    mult = 1;
  else if (unit == "k" || unit == "kb" || unit == "kib")
    mult = 1024.0;
  else if (unit == "m" || unit == "mb" || unit == "mib")
    mult = 1024.0 * 1024.0;
  else if (unit == "g" || unit == "gb" || unit == "gib")
    mult = 1024.0 * 1024.0 * 1024.0;
  else if (unit == "t" || unit == "tb" || unit == "tib")
    mult = 1024.0 * 1024.0 * 1024.0 * 1024.0;
  else
    throw bad("unknown unit");
  const double bytes = std::round(number * mult);
  if (!(bytes >= 1)) throw bad("must be at least one byte");
  if (bytes >= 0x1p63) throw bad("too large");
  return size_t(bytes);
}

void checkMemory(size_t neededBytes, const std::string& what, const std::string& hint) {
  const size_t budget = memoryBudget();
  if (neededBytes <= budget) return;
  std::string msg = what + " needs " + formatBytes(double(neededBytes)) +
                    ", more than the memory budget " + formatBytes(double(budget)) +
                    " (--max-memory)";
  if (!hint.empty()) msg += "; " + hint;
  throw ResourceError(msg);
}

namespace {

constexpr size_t kHugePage = size_t(2) << 20, kLargeFrom = size_t(2) << 20;
constexpr size_t kKeepBlocks = 4, kKeepBytes = size_t(1) << 30;

size_t roundedLarge(size_t bytes) { return (bytes + kHugePage - 1) / kHugePage * kHugePage; }

// Freed large blocks kept for reuse (allocateLarge).
struct LargeBlockCache {
  std::mutex mu;
  std::vector<std::pair<void*, size_t>> blocks;  // (pointer, rounded size)
  size_t bytes = 0;
};

// Never destroyed: a large block may be freed by another static object's destructor at exit.
LargeBlockCache& largeCache() {
  static LargeBlockCache* c = new LargeBlockCache;
  return *c;
}

}  // namespace

void* allocateLarge(size_t bytes) {
  void* p = nullptr;
  if (bytes >= kLargeFrom) {
    const size_t rounded = roundedLarge(bytes);
    {
      LargeBlockCache& c = largeCache();
      std::lock_guard<std::mutex> lock(c.mu);
      size_t best = c.blocks.size();
      for (size_t k = 0; k < c.blocks.size(); ++k)
        if (c.blocks[k].second >= rounded && c.blocks[k].second <= 2 * rounded &&
            (best == c.blocks.size() || c.blocks[k].second < c.blocks[best].second))
          best = k;
      if (best < c.blocks.size()) {
        p = c.blocks[best].first;
        c.bytes -= c.blocks[best].second;
        c.blocks.erase(c.blocks.begin() + std::ptrdiff_t(best));
        return p;
      }
    }
    p = std::aligned_alloc(kHugePage, rounded);
#if defined(MADV_HUGEPAGE)
    if (p) madvise(p, rounded, MADV_HUGEPAGE);  // advice only: no huge pages is no error
#endif
  } else {
    p = std::malloc(bytes > 0 ? bytes : 1);
  }
  if (!p) throw std::bad_alloc();
  return p;
}

void parallelCopy(void* dst, const void* src, size_t bytes) {
  constexpr size_t kPiece = size_t(1) << 20;
  const int64_t pieces = int64_t((bytes + kPiece - 1) / kPiece);
  if (pieces <= 1) {
    if (bytes) std::memcpy(dst, src, bytes);
    return;
  }
#pragma omp parallel for schedule(dynamic, 1)
  for (int64_t k = 0; k < pieces; ++k) {
    const size_t at = size_t(k) * kPiece;
    std::memcpy(static_cast<char*>(dst) + at, static_cast<const char*>(src) + at,
                std::min(kPiece, bytes - at));
  }
}

void freeLarge(void* p, size_t bytes) noexcept {
  if (!p) return;
  if (bytes >= kLargeFrom) {
    const size_t rounded = roundedLarge(bytes);
    LargeBlockCache& c = largeCache();
    std::lock_guard<std::mutex> lock(c.mu);
    // Make room: the oldest blocks go first.
    while (!c.blocks.empty() &&
           (c.blocks.size() >= kKeepBlocks || c.bytes + rounded > kKeepBytes)) {
      std::free(c.blocks.front().first);
      c.bytes -= c.blocks.front().second;
      c.blocks.erase(c.blocks.begin());
    }
    if (rounded <= kKeepBytes) {
      c.blocks.emplace_back(p, rounded);
      c.bytes += rounded;
      return;
    }
  }
  std::free(p);
}

}  // namespace voxcam
