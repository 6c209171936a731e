#pragma once
// Images and the review report of a verification, from the files `voxcam verify` left in a
// directory (simulator/verify_job.h): metrics.json (its "inputs" name the part, program, blank and
// tools), stock.vxs and deviation.bin. Writes DIR/<view>.png (stock coloured by deviation), the
// toolpath overlay, the worst-gouge close-ups, the developed map for cylinder blanks and
// DIR/report.html (self-contained, images embedded); each file under a temporary name renamed on
// success. Throws InputError for missing/bad files, ResourceError when no OSMesa context can be made.
#include <string>
#include <vector>

namespace voxcam::render {

struct ReportJobOptions {
  std::string dir;                              // the verify output directory
  std::vector<std::string> views = {"iso", "top", "front"};
  int width = 1280, height = 960;               // pixels per view
  int closeups = 3;                             // worst gouges shown close up
  bool progress = true;
  // Added by render/: the report's path (empty: DIR/report.html), the close-up size (0: half the
  // view size) and whether timing_s.render is written back into DIR/metrics.json.
  std::string output;
  int closeupWidth = 0, closeupHeight = 0;
  bool updateMetricsTiming = true;
};

// Returns the files written (paths), report.html last.
std::vector<std::string> runReportJob(const ReportJobOptions& opts);

}  // namespace voxcam::render
