#pragma once
// Host entry point of removal_cuda.cu, free of CUDA and Eigen headers (nvcc compiles the .cu
// alone). Only when VOXCAM_HAVE_CUDA. removal.cpp wraps it as a RemovalBackend.
#include <cstddef>
#include <cstdint>

#include "simulator/removal_impl.h"

namespace voxcam::simulator::detail {

// The device-resident stock and the batch pipeline (removal_cuda.cu).
class CudaRemovalCore {
 public:
  // `geom` gives the grid geometry (its pointers are ignored); table/pool/moves are the host
  // stock (slots pool slots); mlo/mhi/mr the material box and radius about X.
  CudaRemovalCore(const StockView& geom, const uint32_t* table, size_t tableCount,
                  const uint8_t* pool, const uint32_t* moves, size_t slots,
                  const ToolShape* tools, size_t toolCount, const double* mlo,
                  const double* mhi, double mr);
  ~CudaRemovalCore();
  CudaRemovalCore(const CudaRemovalCore&) = delete;
  CudaRemovalCore& operator=(const CudaRemovalCore&) = delete;

  void apply(const CutPrimitive* prims, size_t n, PrimResult* results);
  size_t usedSlots() const;
  // Copies the table (tableCount) and the first `slots` pool slots back to the host.
  void download(uint32_t* table, uint8_t* pool, uint32_t* moves, size_t slots) const;

 private:
  struct State;
  State* st_;
};

}  // namespace voxcam::simulator::detail
