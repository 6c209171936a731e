// Links OpenCV imgcodecs into the program as the relief's image decoder (image_load.h). Compiled
// into each program that links voxcam::relief (an INTERFACE source: an archive member nobody
// references would be dropped, and its registration with it).
#include <opencv2/imgcodecs.hpp>

#include "planner/relief/image_load.h"

namespace {

void decodeWithOpenCv(const std::vector<uint8_t>* bytes, cv::Mat* out) {
  *out = cv::imdecode(*bytes, cv::IMREAD_UNCHANGED);
}

[[maybe_unused]] const bool kRegistered =
    (voxcam::relief::setImageDecoder(&decodeWithOpenCv), true);

}  // namespace
