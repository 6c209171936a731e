// The direct libpng decoder (image_png.h) against cv::imdecode(IMREAD_UNCHANGED): every PNG colour
// type and bit depth, palettes with and without tRNS, tRNS on RGB and gray, Adam7 interlacing,
// written by a small libpng writer here (OpenCV writes only some of them). The two must agree in
// type, size and every byte; corrupt and truncated data give an empty Mat.
#include "planner/relief/image_png.h"

#include <gtest/gtest.h>
#include <png.h>

#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <vector>

using namespace voxcam::relief;

namespace {

struct PngSpec {
  int colorType;
  int bitDepth;
  bool interlace = false;
  bool trns = false;  // a tRNS chunk (palette alpha, or one transparent colour/gray)
};

void writeToVector(png_structp png, png_bytep data, png_size_t n) {
  auto* out = static_cast<std::vector<uint8_t>*>(png_get_io_ptr(png));
  out->insert(out->end(), data, data + n);
}
void noFlush(png_structp) {}

// A w × h test pattern of the given type; samples vary per pixel and per channel.
std::vector<uint8_t> makePng(const PngSpec& s, int w, int h) {
  std::vector<uint8_t> out;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    ADD_FAILURE() << "png write failed";
    return {};
  }
  png_set_write_fn(png, &out, &writeToVector, &noFlush);
  png_set_IHDR(png, info, png_uint_32(w), png_uint_32(h), s.bitDepth, s.colorType,
               s.interlace ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  const int maxv = (1 << s.bitDepth) - 1;
  if (s.colorType == PNG_COLOR_TYPE_PALETTE) {
    std::vector<png_color> pal(size_t(maxv) + 1);
    for (size_t k = 0; k < pal.size(); ++k)
      pal[k] = {png_byte(37 * k + 11), png_byte(255 - 19 * k), png_byte(91 * k + 3)};
    png_set_PLTE(png, info, pal.data(), int(pal.size()));
    if (s.trns) {
      std::vector<png_byte> a(pal.size());
      for (size_t k = 0; k < a.size(); ++k) a[k] = png_byte(255 - 60 * k);
      png_set_tRNS(png, info, a.data(), int(a.size()), nullptr);
    }
  } else if (s.trns) {
    png_color_16 c{};
    c.red = c.green = c.blue = c.gray = png_uint_16(std::min(maxv, 3));
    png_set_tRNS(png, info, nullptr, 0, &c);
  }
  png_write_info(png, info);
  const int channels = png_get_channels(png, info);
  const size_t rowBytes = png_get_rowbytes(png, info);
  std::vector<std::vector<png_byte>> rows(size_t(h), std::vector<png_byte>(rowBytes, 0));
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c)
      for (int k = 0; k < channels; ++k) {
        const int v = (c * 7 + r * 13 + k * 29 + c * r) % (maxv + 1);
        auto& row = rows[size_t(r)];
        const size_t sample = size_t(c) * size_t(channels) + size_t(k);
        if (s.bitDepth == 16) {
          row[2 * sample] = png_byte(v >> 8);
          row[2 * sample + 1] = png_byte(v);
        } else if (s.bitDepth == 8) {
          row[sample] = png_byte(v);
        } else {  // packed, most significant bits first
          const size_t bit = sample * size_t(s.bitDepth);
          row[bit / 8] |= png_byte(v << (8 - s.bitDepth - int(bit % 8)));
        }
      }
  std::vector<png_bytep> ptrs;
  for (auto& r : rows) ptrs.push_back(r.data());
  png_write_image(png, ptrs.data());
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return out;
}

void expectSameAsOpenCv(const std::vector<uint8_t>& bytes, const std::string& what) {
  const cv::Mat ref = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  const cv::Mat got = decodePngDirect(bytes.data(), bytes.size());
  ASSERT_FALSE(ref.empty()) << what;
  ASSERT_FALSE(got.empty()) << what;
  EXPECT_EQ(got.type(), ref.type()) << what;
  ASSERT_EQ(got.size(), ref.size()) << what;
  const size_t rowBytes = size_t(ref.cols) * ref.elemSize();
  for (int r = 0; r < ref.rows; ++r)
    ASSERT_EQ(std::memcmp(got.ptr(r), ref.ptr(r), rowBytes), 0) << what << " row " << r;
}

}  // namespace

TEST(ImagePng, EveryColourTypeAndDepthMatchesOpenCv) {
  const std::vector<PngSpec> specs = {
      {PNG_COLOR_TYPE_GRAY, 1},        {PNG_COLOR_TYPE_GRAY, 2},
      {PNG_COLOR_TYPE_GRAY, 4},        {PNG_COLOR_TYPE_GRAY, 8},
      {PNG_COLOR_TYPE_GRAY, 16},       {PNG_COLOR_TYPE_GRAY, 8, false, true},
      {PNG_COLOR_TYPE_GRAY, 16, true}, {PNG_COLOR_TYPE_RGB, 8},
      {PNG_COLOR_TYPE_RGB, 16},        {PNG_COLOR_TYPE_RGB, 8, false, true},
      {PNG_COLOR_TYPE_RGB, 8, true},   {PNG_COLOR_TYPE_RGB_ALPHA, 8},
      {PNG_COLOR_TYPE_RGB_ALPHA, 16},  {PNG_COLOR_TYPE_GRAY_ALPHA, 8},
      {PNG_COLOR_TYPE_GRAY_ALPHA, 16}, {PNG_COLOR_TYPE_PALETTE, 1},
      {PNG_COLOR_TYPE_PALETTE, 2},     {PNG_COLOR_TYPE_PALETTE, 4},
      {PNG_COLOR_TYPE_PALETTE, 8},     {PNG_COLOR_TYPE_PALETTE, 4, false, true},
      {PNG_COLOR_TYPE_PALETTE, 8, true, true}};
  for (const PngSpec& s : specs) {
    const std::string what = "color type " + std::to_string(s.colorType) + ", " +
                             std::to_string(s.bitDepth) + " bit" +
                             (s.interlace ? ", interlaced" : "") + (s.trns ? ", tRNS" : "");
    // Odd sizes: packed rows end mid-byte, Adam7 passes are uneven.
    expectSameAsOpenCv(makePng(s, 37, 23), what);
  }
}

TEST(ImagePng, OpenCvWrittenPngsMatch) {
  cv::Mat g16(40, 50, CV_16UC1), bgr(31, 17, CV_8UC3), g8(29, 43, CV_8UC1);
  cv::randu(g16, 0, 65535);
  cv::randu(bgr, 0, 255);
  cv::randu(g8, 0, 255);
  std::vector<uint8_t> b;
  cv::imencode(".png", g16, b);
  expectSameAsOpenCv(b, "16-bit gray from OpenCV");
  cv::imencode(".png", bgr, b);
  expectSameAsOpenCv(b, "BGR from OpenCV");
  cv::imencode(".png", g8 > 128, b, {cv::IMWRITE_PNG_BILEVEL, 1});
  expectSameAsOpenCv(b, "bilevel from OpenCV");
}

TEST(ImagePng, CorruptAndTruncatedGiveAnEmptyMat) {
  std::vector<uint8_t> b = makePng({PNG_COLOR_TYPE_RGB, 8}, 64, 64);
  ASSERT_GT(b.size(), 100u);
  EXPECT_TRUE(decodePngDirect(b.data(), b.size() / 2).empty());  // truncated in the data
  EXPECT_TRUE(decodePngDirect(b.data(), 20).empty());            // truncated in IHDR
  EXPECT_TRUE(decodePngDirect(b.data(), 4).empty());             // not even a signature
  std::vector<uint8_t> bad = b;
  for (size_t k = 60; k < bad.size() - 20; k += 7) bad[k] ^= 0x5a;  // damaged compressed data
  EXPECT_TRUE(decodePngDirect(bad.data(), bad.size()).empty());
  bad = b;
  bad[0] = 'X';  // bad signature
  EXPECT_TRUE(decodePngDirect(bad.data(), bad.size()).empty());
}
