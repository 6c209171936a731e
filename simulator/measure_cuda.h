#pragma once
// Host entry point of measure_cuda.cu, free of CUDA and Eigen headers (nvcc compiles the .cu
// alone). Only when VOXCAM_HAVE_CUDA; measure.cpp calls it for the per-sample evaluation
// (MeasureEval::alongNormal of measure_impl.h) of every surface sample.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "simulator/measure_impl.h"

namespace voxcam::simulator::detail {

// What the device copy holds: `view` with host pointers, and the element counts behind them.
struct MeasureDeviceData {
  MeasureView view;
  BlankShape blank;  // analytic (box or cylinder)
  size_t nPrims, nShapes, nChunks, nGroups, nTable, nMovePool, nBytePool;
};

struct MeasureDeviceTiming {
  double uploadS = 0;    // samples to the device
  double kernelS = 0;    // both kernel tiers (CUDA events)
  double downloadS = 0;  // results back
  size_t tier2 = 0;      // samples re-run with the large (global-memory) lists
  size_t host = 0;       // samples the device could not hold (hostNeeded = 1)
};

// The device-resident copy of a Measurer's data (uploaded once) and the sample kernels.
class CudaMeasureCore {
 public:
  // Throws std::runtime_error on a CUDA error (measure.cpp turns it into a ResourceError).
  explicit CudaMeasureCore(const MeasureDeviceData& d);
  ~CudaMeasureCore();
  CudaMeasureCore(const CudaMeasureCore&) = delete;
  CudaMeasureCore& operator=(const CudaMeasureCore&) = delete;

  // pn: 6 doubles per sample (p then its outward unit normal n, mm). out[i] is valid where
  // hostNeeded[i] == 0; elsewhere the host measures the sample.
  void evaluate(const double* pn, size_t count, MeasureResult* out, uint8_t* hostNeeded,
                MeasureDeviceTiming* timing);

  // The same without the copies: the caller writes the samples into stage(count) (pinned host
  // memory, 6 doubles per sample, valid until the next stage call), evaluateStaged measures them
  // and returns the results in pinned host memory (valid until the next call); the indices of the
  // samples the host must measure itself are put in hostIdx. The device copies of the samples and
  // results stay readable (deviceSamples / deviceResults) for a later pass on the device.
  double* stage(size_t count);
  const MeasureResult* evaluateStaged(size_t count, std::vector<uint32_t>& hostIdx,
                                      MeasureDeviceTiming* timing);
  const double* deviceSamples() const;
  const MeasureResult* deviceResults() const;

 private:
  struct State;
  State* st_;
};

}  // namespace voxcam::simulator::detail
