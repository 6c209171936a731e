#pragma once
// Memory accounting: every large allocation (voxel grids, pools) is estimated first and refused
// with a ResourceError that says how much it needs when it would exceed the budget.
#include <cstddef>
#include <string>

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

}  // namespace voxcam
