#pragma once
// The size of an image read from its header bytes alone, before anything is decoded, so an absurd
// header (100k × 100k) is refused with an InputError instead of an allocation. BMP, PNG, JPEG and
// TIFF; for uncompressed BMP also the pixel data the file must hold (a truncated file is caught).
#include <cstdint>
#include <string>

namespace voxcam::relief {

struct ImageHeader {
  std::string format;  // "bmp", "png", "jpeg", "tiff"
  int64_t width = 0, height = 0;
  int bitsPerPixel = 0;     // when the header says (BMP, PNG: bit depth × channels)
  int64_t neededBytes = 0;  // uncompressed BMP: offset + padded rows; else 0
};

// Parses the first bytes of a file (`bytes`, `size` of the whole buffer). Throws InputError naming
// `where`: unknown format ("unsupported image format"), zero or negative size, truncated header.
ImageHeader parseImageHeader(const uint8_t* bytes, size_t size, const std::string& where);

// Largest image side and pixel count accepted (OpenCV's own decoder limit is 2^30 pixels).
constexpr int64_t kMaxImageSide = 100000;
constexpr int64_t kMaxImagePixels = int64_t(1) << 28;

}  // namespace voxcam::relief
