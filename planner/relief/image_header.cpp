#include "planner/relief/image_header.h"

#include <cstring>

#include "core/errors.h"

namespace voxcam::relief {

namespace {

uint32_t le32(const uint8_t* p) { return p[0] | p[1] << 8 | p[2] << 16 | uint32_t(p[3]) << 24; }
uint16_t le16(const uint8_t* p) { return uint16_t(p[0] | p[1] << 8); }
uint32_t be32(const uint8_t* p) { return uint32_t(p[0]) << 24 | p[1] << 16 | p[2] << 8 | p[3]; }
uint16_t be16(const uint8_t* p) { return uint16_t(p[0] << 8 | p[1]); }

ImageHeader bmp(const uint8_t* b, size_t n, const std::string& where) {
  if (n < 26) throw InputError("truncated BMP header", where);
  ImageHeader h;
  h.format = "bmp";
  const uint32_t offset = le32(b + 10), dib = le32(b + 14);
  int64_t w, hh;
  int bits, compression = 0;
  if (dib == 12) {  // OS/2 BITMAPCOREHEADER
    w = le16(b + 18);
    hh = le16(b + 20);
    bits = le16(b + 24);
  } else {
    if (n < 34 || dib < 40) throw InputError("truncated or unknown BMP info header", where);
    w = int32_t(le32(b + 18));
    hh = int32_t(le32(b + 22));
    bits = le16(b + 28);
    compression = int(le32(b + 30));
  }
  if (hh < 0) hh = -hh;  // top-down rows
  h.width = w;
  h.height = hh;
  h.bitsPerPixel = bits;
  if (bits != 1 && bits != 4 && bits != 8 && bits != 16 && bits != 24 && bits != 32)
    throw InputError("unsupported BMP: " + std::to_string(bits) + " bits per pixel", where);
  if (w > 0 && hh > 0 && w <= kMaxImageSide && hh <= kMaxImageSide &&
      (compression == 0 || compression == 3)) {
    const int64_t row = ((w * bits + 31) / 32) * 4;
    h.neededBytes = int64_t(offset) + row * hh;
  }
  return h;
}

ImageHeader png(const uint8_t* b, size_t n, const std::string& where) {
  if (n < 26 || std::memcmp(b + 12, "IHDR", 4) != 0)
    throw InputError("truncated PNG header", where);
  ImageHeader h;
  h.format = "png";
  h.width = be32(b + 16);
  h.height = be32(b + 20);
  // Walk the chunks: a file cut short fails here with our message instead of libpng's.
  size_t o = 8;
  bool end = false;
  while (o + 12 <= n) {
    const uint64_t len = be32(b + o);
    if (std::memcmp(b + o + 4, "IEND", 4) == 0) {
      end = true;
      break;
    }
    o += 12 + len;
  }
  if (!end) throw InputError("truncated PNG (no IEND chunk)", where);
  const int depth = b[24], type = b[25];
  const int channels = type == 0   ? 1
                       : type == 2 ? 3
                       : type == 3 ? 1
                       : type == 4 ? 2
                       : type == 6 ? 4
                                   : 0;
  h.bitsPerPixel = depth * channels;
  return h;
}

ImageHeader jpeg(const uint8_t* b, size_t n, const std::string& where) {
  ImageHeader h;
  h.format = "jpeg";
  size_t i = 2;
  while (i + 4 <= n) {
    if (b[i] != 0xFF) throw InputError("corrupt JPEG marker", where);
    const uint8_t m = b[i + 1];
    if (m == 0xFF) {
      ++i;
      continue;
    }
    if (m == 0xD8 || (m >= 0xD0 && m <= 0xD7) || m == 0x01) {
      i += 2;
      continue;
    }
    const size_t len = be16(b + i + 2);
    const bool sof = m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC;
    if (sof) {
      if (i + 9 > n) break;
      // A complete file ends with EOI (trailing padding allowed); libjpeg would only warn.
      size_t e = n;
      while (e > 2 && b[e - 1] != 0xD9) --e;
      if (e < 2 || b[e - 2] != 0xFF)
        throw InputError("truncated JPEG (no end-of-image marker)", where);
      h.height = be16(b + i + 5);
      h.width = be16(b + i + 7);
      h.bitsPerPixel = b[i + 4];
      return h;
    }
    if (m == 0xD9 || m == 0xDA || len < 2) break;  // end of image / scan data before any frame
    i += 2 + len;
  }
  throw InputError("truncated JPEG: no frame header", where);
}

ImageHeader tiff(const uint8_t* b, size_t n, const std::string& where) {
  const bool le = b[0] == 'I';
  auto r16 = [&](size_t o) { return le ? le16(b + o) : be16(b + o); };
  auto r32 = [&](size_t o) { return le ? le32(b + o) : be32(b + o); };
  ImageHeader h;
  h.format = "tiff";
  const size_t ifd = r32(4);
  if (ifd + 2 > n) throw InputError("truncated TIFF header", where);
  const size_t count = r16(ifd);
  for (size_t k = 0; k < count; ++k) {
    const size_t e = ifd + 2 + 12 * k;
    if (e + 12 > n) throw InputError("truncated TIFF directory", where);
    const int tag = r16(e), type = r16(e + 2);
    const int64_t v = type == 3 ? r16(e + 8) : int64_t(r32(e + 8));
    if (tag == 256) h.width = v;
    if (tag == 257) h.height = v;
  }
  return h;
}

}  // namespace

ImageHeader parseImageHeader(const uint8_t* b, size_t n, const std::string& where) {
  if (n == 0) throw InputError("image file is empty", where);
  ImageHeader h;
  static const uint8_t kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  if (n >= 2 && b[0] == 'B' && b[1] == 'M')
    h = bmp(b, n, where);
  else if (n >= 8 && std::memcmp(b, kPng, 8) == 0)
    h = png(b, n, where);
  else if (n >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF)
    h = jpeg(b, n, where);
  else if (n >= 8 && ((b[0] == 'I' && b[1] == 'I' && b[2] == 42 && b[3] == 0) ||
                      (b[0] == 'M' && b[1] == 'M' && b[2] == 0 && b[3] == 42)))
    h = tiff(b, n, where);
  else
    throw InputError("unsupported image format (expected BMP, PNG, JPEG or TIFF)", where);
  if (h.width <= 0 || h.height <= 0)
    throw InputError(
        "image has zero size (" + std::to_string(h.width) + " x " + std::to_string(h.height) + ")",
        where);
  if (h.width > kMaxImageSide || h.height > kMaxImageSide || h.width * h.height > kMaxImagePixels)
    throw InputError("image too large: " + std::to_string(h.width) + " x " +
                         std::to_string(h.height) + " pixels (at most " +
                         std::to_string(kMaxImagePixels) + " pixels)",
                     where);
  if (h.neededBytes > 0 && int64_t(n) < h.neededBytes)
    throw InputError("truncated BMP: " + std::to_string(n) + " bytes, the header needs " +
                         std::to_string(h.neededBytes),
                     where);
  return h;
}

}  // namespace voxcam::relief
