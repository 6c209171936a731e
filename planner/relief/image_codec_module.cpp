// The image codec plugin module (voxcam-imgcodecs.so, planner/relief/image_load.h): OpenCV
// imgcodecs behind one C symbol, loaded by the CLI only when an image other than PNG is decoded.
// Links OpenCV only (no voxcam code, so no second copy of any voxcam global).
#include <opencv2/imgcodecs.hpp>

#include "planner/relief/image_load.h"

extern "C" __attribute__((visibility("default"))) void voxcam_imdecode_v1(
    const std::vector<uint8_t>* bytes, cv::Mat* out) {
  *out = cv::imdecode(*bytes, cv::IMREAD_UNCHANGED);
}

// The type the loader casts the symbol to.
static_assert(
    std::is_same_v<decltype(&voxcam_imdecode_v1), voxcam::relief::ImageDecoder>);
