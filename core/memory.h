#pragma once
// Memory accounting: every large allocation (voxel grids, pools) is estimated first and refused
// with a ResourceError that says how much it needs when it would exceed the budget.
#include <cstddef>
#include <memory>
#include <string>
#include <utility>

namespace voxcam {

// Physical RAM of this machine in bytes (0 if unknown).
size_t physicalMemoryBytes();
// The budget: set by --max-memory, default 60 % of physical RAM (or of the container's cgroup
// limit when lower). setMemoryBudget(0) restores the default.
size_t memoryBudget();
void setMemoryBudget(size_t bytes);
// Parses "512M", "4G", "1.5GiB", "800000000" into bytes; K/M/G/T with or without "B" or "iB" are
// all binary (1024) multiples; case is ignored, a space may precede the unit. Throws UsageError
// (also for less than one byte).
size_t parseByteSize(const std::string& s);
// Throws ResourceError "<what> needs <needed>, more than the memory budget <budget> (--max-memory)"
// plus `hint` when given (e.g. "the largest voxel that fits is 0.12 mm").
void checkMemory(size_t neededBytes, const std::string& what, const std::string& hint = {});

// An allocator whose value construction (vector(n), resize(n)) leaves the elements as the
// storage holds them: for large arrays of implicit-lifetime aggregates (every field written by a
// parallel pass right after), where vector's serial value-initialisation would first-touch all
// the pages on one thread (80 MB of measurement samples: ~30 ms before any work). Construction
// with arguments is the usual one.
//
// Large blocks (≥ 2 MiB) are 2 MiB aligned and asked to be backed by transparent huge pages
// where the kernel offers them on request: a fresh 80 MB array otherwise costs 20,000 page faults
// on its first touch, most of the sampling time on a virtual machine. The last few large blocks
// freed are kept (at most 4, 1 GiB in all) and handed out again for a request they fit within
// twice its size: glibc returns every block above 32 MiB to the system, so a repeated measurement
// would pay those faults each time (as jemalloc or tcmalloc would not).
void* allocateLarge(size_t bytes);  // throws std::bad_alloc
void freeLarge(void* p, size_t bytes) noexcept;

// memcpy on all threads (first-touching fresh destination pages on all of them).
void parallelCopy(void* dst, const void* src, size_t bytes);

template <typename T>
struct NoInitAllocator : std::allocator<T> {
  using value_type = T;
  template <typename U>
  struct rebind {
    using other = NoInitAllocator<U>;
  };
  NoInitAllocator() noexcept = default;
  template <typename U>
  NoInitAllocator(const NoInitAllocator<U>&) noexcept {}
  T* allocate(size_t n) { return static_cast<T*>(allocateLarge(n * sizeof(T))); }
  void deallocate(T* p, size_t n) noexcept { freeLarge(p, n * sizeof(T)); }
  template <typename U>
  void construct(U*) noexcept {}
  template <typename U, typename... A>
  void construct(U* p, A&&... a) {
    ::new (static_cast<void*>(p)) U(std::forward<A>(a)...);
  }
};

}  // namespace voxcam
