#include "planner/relief/image_load.h"

#include <atomic>
#include <fstream>
#include <opencv2/core/utils/logger.hpp>

#include "core/errors.h"
#include "core/memory.h"
#include "planner/relief/gray.h"
#include "planner/relief/image_header.h"
#include "planner/relief/image_png.h"
#include "planner/relief/module_load.h"

namespace voxcam::relief {

namespace {

std::atomic<ImageDecoder> gDecoder{nullptr};

// cv::imdecode(bytes, IMREAD_UNCHANGED): linked in (setImageDecoder), else the plugin module.
cv::Mat opencvDecode(const std::vector<uint8_t>& bytes) {
  ImageDecoder d = gDecoder.load();
  if (!d)
    d = reinterpret_cast<ImageDecoder>(
        moduleSymbol(kImageCodecModule, "voxcam_imdecode_v1", "image codec (OpenCV imgcodecs)"));
  cv::Mat out;
  d(&bytes, &out);
  return out;
}

}  // namespace

void setImageDecoder(ImageDecoder d) { gDecoder.store(d); }

LoadedImage decodeGrayImage(const std::vector<uint8_t>& bytes, const std::string& where) {
  const ImageHeader h = parseImageHeader(bytes.data(), bytes.size(), where);
  // Decoded (≤ 4 × 16 bit) + gray float + heights + spline fit (doubles) + fine grid: ~48 B/pixel.
  checkMemory(size_t(h.width * h.height) * 48,
              "image " + std::to_string(h.width) + " x " + std::to_string(h.height));
  // OpenCV's decoders print warnings of their own for bad data; our error line says it once.
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
  cv::Mat decoded;
  try {
    // PNG, the usual relief input, through libpng directly: the same Mat as OpenCV's decoder
    // (tests/relief/image_load_test.cpp compares them) without loading imgcodecs.
    decoded = h.format == "png" ? decodePngDirect(bytes.data(), bytes.size()) : opencvDecode(bytes);
  } catch (const cv::Exception& e) {
    throw InputError("cannot decode " + h.format + " image: " + e.msg, where);
  }
  if (decoded.empty())
    throw InputError("cannot decode " + h.format + " image (corrupt or truncated)", where);
  if (decoded.cols != h.width || decoded.rows != h.height)
    throw InputError("decoded size differs from the header", where);
  LoadedImage out;
  out.format = h.format;
  out.channels = decoded.channels();
  out.bitDepth = decoded.depth() == CV_16U ? 16 : decoded.depth() == CV_32F ? 32 : 8;
  out.gray = grayFromDecoded(decoded, where);
  return out;
}

LoadedImage loadGrayImage(const std::string& path) {
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  if (!f) throw InputError("cannot open image", path);
  const std::streamoff size = f.tellg();
  if (size < 0) throw InputError("cannot read image", path);
  // The whole file (its size on disk, not what its header claims), then the header is checked.
  std::vector<uint8_t> bytes(static_cast<size_t>(size));
  f.seekg(0);
  f.read(reinterpret_cast<char*>(bytes.data()), size);
  if (!f) throw InputError("cannot read image", path);
  return decodeGrayImage(bytes, path);
}

}  // namespace voxcam::relief
