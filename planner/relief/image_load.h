#pragma once
// Image file → gray in [0, 1] (CV_32FC1, white = 1) through OpenCV imgcodecs: BMP 1/4/8-bit with
// colour maps, 16/24/32-bit (bottom-up or top-down rows, row padding: OpenCV's decoder), PNG 8 and
// 16 bit (16-bit kept; decoded by libpng with OpenCV's transformations, image_png.h), JPEG, TIFF.
// The header is checked first (image_header.h) and the memory the decoded image and the pipeline
// need is checked against the budget (core/memory.h). imgcodecs itself is linked in by
// voxcam::relief (image_codec_opencv.cpp registers it); the CLI, which links voxcam_relief_job
// only, loads it from the module kImageCodecModule beside the executable when a non-PNG image
// comes (ResourceError if the module is missing).
#include <opencv2/core.hpp>
#include <cstdint>
#include <string>
#include <vector>

namespace voxcam::relief {

// cv::imdecode(*bytes, cv::IMREAD_UNCHANGED) into *out; may throw cv::Exception.
using ImageDecoder = void (*)(const std::vector<uint8_t>* bytes, cv::Mat* out);
// The plugin module's file name (it exports `voxcam_imdecode_v1`, an ImageDecoder).
inline constexpr const char* kImageCodecModule = "voxcam-imgcodecs.so";
void setImageDecoder(ImageDecoder d);

struct LoadedImage {
  cv::Mat gray;  // CV_32FC1 in [0, 1]
  std::string format;
  int bitDepth = 8;  // per channel, as decoded (16 for 16-bit PNG)
  int channels = 1;  // as decoded
};

// Throws InputError naming the path: missing/unreadable, empty, unsupported, zero size, too large,
// truncated or undecodable; ResourceError over the memory budget.
LoadedImage loadGrayImage(const std::string& path);
// The same from bytes in memory (`where` names them in errors).
LoadedImage decodeGrayImage(const std::vector<uint8_t>& bytes, const std::string& where);

}  // namespace voxcam::relief
