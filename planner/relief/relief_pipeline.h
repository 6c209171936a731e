#pragma once
// The relief pipeline after image decoding (what the benchmark times and runReliefJob calls):
// gray → smoothing → heights → (elliptic arch) → B-spline fit → fine grid → (roughing) →
// finishing CL passes → chord-rule thinning → linked Toolpath, flat or 4-axis.
#include <opencv2/core.hpp>

#include "core/mesh.h"
#include "gcode/toolpath.h"
#include "planner/relief/field_grid.h"
#include "planner/relief/relief_job.h"

namespace voxcam::relief {

struct ReliefStats {
  int cols = 0, rows = 0;
  double width = 0, height = 0, depth = 0;  // mm
  double gridSpacing = 0, stepover = 0;     // mm
  double maxCurvature = 0;                  // 1/mm, largest |normal curvature| sampled
  size_t finishPasses = 0, finishDense = 0, finishPoints = 0;
  size_t roughPasses = 0, roughDense = 0, roughPoints = 0;
  double smoothS = 0, heightsS = 0, splineS = 0, fieldS = 0, roughS = 0, finishS = 0, chordS = 0,
         totalS = 0;
};

struct ReliefPlan {
  gcode::Toolpath toolpath;
  FieldGrid field;  // the surface the CL points are gouge-free against
  bool cylinder = false;
  double radius = 0;      // cylinder radius
  double partBottom = 0;  // flat: block bottom
  ReliefStats stats;
};

// gray: CV_32FC1 in [0, 1]. Throws UsageError/InputError for bad options (naming the option).
ReliefPlan planRelief(const cv::Mat& gray, const ReliefJobOptions& opts);
// The target part of a plan (relief_part.h).
Mesh reliefPartMesh(const ReliefPlan& plan);

}  // namespace voxcam::relief

namespace voxcam::relief {

// Grows the heap by `bytes` once and marks it for transparent huge pages, then returns it to
// malloc (which keeps it while M_TRIM_THRESHOLD/M_MMAP_THRESHOLD are raised): the pipeline's big
// buffers then fault in 2 MB pages instead of 4 kB ones — on a VM each fault is expensive and
// they were ~18 % of the pipeline's time. Best effort: does nothing where madvise refuses.
void reserveHugePageHeap(size_t bytes);

}  // namespace voxcam::relief
