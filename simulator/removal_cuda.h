#pragma once
// Host entry point of removal_cuda.cu, free of CUDA and Eigen headers (nvcc compiles the .cu
// alone). Only when VOXCAM_HAVE_CUDA. removal.cpp wraps it as a RemovalBackend.
#include <cstddef>
#include <cstdint>
#include <functional>

#include "simulator/collision_impl.h"
#include "simulator/removal_impl.h"

namespace voxcam::simulator::detail {

// The device-resident stock and the batch pipeline (removal_cuda.cu).
class CudaRemovalCore {
 public:
  // `geom` gives the grid geometry (its pointers are ignored); table/pool/moves are the host
  // stock (slots pool slots); mlo/mhi/mr the material box and radius about X. movesSet (one
  // byte per slot, or null: all) says which slots' attribution holds any move: the others are
  // all kNoMove and are set on the device by a memset instead of copied (a fresh blank's
  // attribution is 4/5 of the stock's bytes and all kNoMove).
  CudaRemovalCore(const StockView& geom, const uint32_t* table, size_t tableCount,
                  const uint8_t* pool, const uint32_t* moves, size_t slots,
                  const ToolShape* tools, size_t toolCount, const double* mlo,
                  const double* mhi, double mr, const uint8_t* movesSet);
  ~CudaRemovalCore();
  CudaRemovalCore(const CudaRemovalCore&) = delete;
  CudaRemovalCore& operator=(const CudaRemovalCore&) = delete;

  void apply(const CutPrimitive* prims, size_t n, PrimResult* results);
  // The collision check (collision_impl.h) of n primitives against the device stock as it is
  // now; shapes by CutPrimitive::tool (nShapes of them).
  void checkCollisions(const CutPrimitive* prims, size_t n, const CheckShape* shapes,
                       size_t nShapes, double horizon, CheckResult* out);
  size_t usedSlots() const;
  // Copies the table (tableCount) and the first `slots` pool slots back to the host.
  void download(uint32_t* table, uint8_t* pool, uint32_t* moves, size_t slots) const;

  // Receives n downloaded slots: slot slots[i]'s bytes at bytes + i * kBV, its attribution at
  // moves + i * kBV (valid during the call only).
  using SlotSink = std::function<void(const uint32_t* slots, size_t n, const uint8_t* bytes,
                                      const uint32_t* moves)>;
  // The download for sync + compact: classifies every allocated brick on the device as
  // Stock::compact does (verdict: tableCount bytes, kVerdict*), copies the table (tableCount),
  // calls `placed` (the host may retag and move bricks in `table` now) and hands `sink` only the
  // slots that the device wrote (or allocated) and whose brick is kept, by device slot: the host
  // still holds the bytes of the slots it uploaded and the device never wrote, and the slots of
  // freed bricks are dead. The sink runs while the next chunk is copied. Returns false (nothing
  // done) for the v0 pipeline, which does not track written slots.
  bool downloadForCompact(uint32_t* table, uint8_t* verdict, const std::function<void()>& placed,
                          const SlotSink& sink) const;

 private:
  struct State;
  State* st_;
};

}  // namespace voxcam::simulator::detail
