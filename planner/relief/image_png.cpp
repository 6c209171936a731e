#include "planner/relief/image_png.h"

#include <png.h>

#include <csetjmp>
#include <cstring>
#include <memory>
#include <vector>

namespace voxcam::relief {

namespace {

struct Source {
  const uint8_t* data;
  size_t size;
  size_t pos;
};

void readFromMemory(png_structp png, png_bytep out, png_size_t n) {
  auto* s = static_cast<Source*>(png_get_io_ptr(png));
  if (n > s->size - s->pos) png_error(png, "truncated");
  std::memcpy(out, s->data + s->pos, n);
  s->pos += n;
}

// libpng's default handlers print to stderr; the caller reports one error line of its own.
void silentError(png_structp png, png_const_charp) { png_longjmp(png, 1); }
void silentWarning(png_structp, png_const_charp) {}

}  // namespace

cv::Mat decodePngDirect(const uint8_t* data, size_t size) {
  if (size < 8 || png_sig_cmp(data, 0, 8) != 0) return {};
  png_structp png =
      png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, &silentError, &silentWarning);
  if (!png) return {};
  png_infop info = png_create_info_struct(png);
  png_infop endInfo = png_create_info_struct(png);
  Source src{data, size, 0};
  // What changes between setjmp and a longjmp must not live in this frame's registers (its value
  // would be indeterminate after the jump): the image and row pointers sit behind a pointer set
  // before setjmp, the flag is volatile.
  struct Out {
    cv::Mat img;
    std::vector<png_bytep> rows;
  };
  const auto out = std::make_unique<Out>();
  cv::Mat& img = out->img;
  volatile bool ok = false;
  if (info && endInfo && setjmp(png_jmpbuf(png)) == 0) {
    png_set_read_fn(png, &src, &readFromMemory);
    png_read_info(png, info);
    png_uint_32 w = 0, h = 0;
    int bitDepth = 0, colorType = 0;
    png_get_IHDR(png, info, &w, &h, &bitDepth, &colorType, nullptr, nullptr, nullptr);
    if ((bitDepth <= 8 || bitDepth == 16) && w > 0 && h > 0 && w <= 0x7fffffff &&
        h <= 0x7fffffff) {
      // OpenCV's PngDecoder::readHeader: the channel count.
      int cn = 1;
      if (colorType == PNG_COLOR_TYPE_RGB || colorType == PNG_COLOR_TYPE_PALETTE) {
        png_bytep trans = nullptr;
        int numTrans = 0;
        png_color_16p transValues = nullptr;
        png_get_tRNS(png, info, &trans, &numTrans, &transValues);
        cn = numTrans > 0 ? 4 : 3;
      } else if (colorType == PNG_COLOR_TYPE_GRAY_ALPHA || colorType == PNG_COLOR_TYPE_RGB_ALPHA) {
        cn = 4;
      }
      const int depth = bitDepth == 16 ? CV_16U : CV_8U;
      // OpenCV's PngDecoder::readData with the image of that type.
      const bool color = cn > 1;
      if (bitDepth == 16) png_set_swap(png);  // little-endian host
      if (cn < 4)
        png_set_strip_alpha(png);
      else
        png_set_tRNS_to_alpha(png);
      if (colorType == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
      if ((colorType & PNG_COLOR_MASK_COLOR) == 0 && bitDepth < 8)
        png_set_expand_gray_1_2_4_to_8(png);
      if ((colorType & PNG_COLOR_MASK_COLOR) && color)
        png_set_bgr(png);
      else if (color)
        png_set_gray_to_rgb(png);
      else
        png_set_rgb_to_gray(png, 1, 0.299, 0.587);
      png_set_interlace_handling(png);
      png_read_update_info(png, info);
      img.create(int(h), int(w), CV_MAKETYPE(depth, cn));
      if (png_get_rowbytes(png, info) <= img.step[0]) {
        out->rows.resize(h);
        for (png_uint_32 y = 0; y < h; ++y) out->rows[y] = img.ptr<png_byte>(int(y));
        png_read_image(png, out->rows.data());
        png_read_end(png, endInfo);
        ok = true;
      }
    }
  }
  png_destroy_read_struct(&png, info ? &info : nullptr, endInfo ? &endInfo : nullptr);
  if (!ok) return {};
  return img;
}

}  // namespace voxcam::relief
