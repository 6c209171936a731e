#pragma once
// PNG decoding through libpng directly, with the transformations OpenCV 4.6's PNG decoder applies
// under cv::IMREAD_UNCHANGED (so the cv::Mat is the one cv::imdecode would return: 8 or 16 bit,
// 1 channel for gray, BGR for RGB/palette, BGRA with alpha or tRNS, gray+alpha as BGRA). Why: the
// relief's usual input then decodes without loading OpenCV imgcodecs, whose ~150 shared libraries
// (GDAL, codecs) cost more CPU time to load than the whole 2000 x 2000 decode.
#include <cstddef>
#include <cstdint>
#include <opencv2/core.hpp>

namespace voxcam::relief {

// Empty Mat when libpng rejects the data (corrupt, truncated, unsupported); never throws for bad
// data. Allocates the image (cv::Mat) only.
cv::Mat decodePngDirect(const uint8_t* data, size_t size);

}  // namespace voxcam::relief
