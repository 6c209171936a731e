// Image loading: paletted BMPs of 1, 4 and 8 bits (written by a small writer here: OpenCV cannot
// write them), 24-bit bottom-up and top-down, 16-bit PNG depth resolution, JPEG, TIFF, alpha over
// white, the gray formula, and bad files with one clear InputError.
#include "planner/relief/image_load.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "core/errors.h"
#include "planner/relief/gray.h"
#include "planner/relief/image_header.h"

using namespace voxcam;
using namespace voxcam::relief;

namespace {

std::string tmp(const std::string& name) { return ::testing::TempDir() + "relief_img_" + name; }

void put16(std::vector<uint8_t>& b, uint32_t v) {
  b.push_back(uint8_t(v));
  b.push_back(uint8_t(v >> 8));
}
void put32(std::vector<uint8_t>& b, uint32_t v) {
  put16(b, v & 0xffff);
  put16(b, v >> 16);
}

// A BMP with `bits` per pixel: 1/4/8 use `palette` (BGR) and `index(c, r)`; 24 uses `bgr(c, r)`.
// Rows bottom-up (or top-down with a negative height), each padded to 4 bytes.
std::vector<uint8_t> makeBmp(int w, int h, int bits,
                             const std::vector<std::array<uint8_t, 3>>& palette,
                             const std::function<int(int, int)>& index,
                             const std::function<std::array<uint8_t, 3>(int, int)>& bgr = {},
                             bool topDown = false) {
  const int rowBytes = ((w * bits + 31) / 32) * 4;
  const uint32_t palBytes = bits <= 8 ? uint32_t(4 * palette.size()) : 0;
  const uint32_t offset = 14 + 40 + palBytes;
  std::vector<uint8_t> b;
  b.push_back('B');
  b.push_back('M');
  put32(b, offset + uint32_t(rowBytes * h));
  put32(b, 0);
  put32(b, offset);
  put32(b, 40);
  put32(b, uint32_t(w));
  put32(b, topDown ? uint32_t(-h) : uint32_t(h));
  put16(b, 1);
  put16(b, uint16_t(bits));
  put32(b, 0);
  put32(b, uint32_t(rowBytes * h));
  put32(b, 2835);
  put32(b, 2835);
  put32(b, bits <= 8 ? uint32_t(palette.size()) : 0);
  put32(b, 0);
  if (bits <= 8)
    for (const auto& p : palette) {
      b.push_back(p[0]);
      b.push_back(p[1]);
      b.push_back(p[2]);
      b.push_back(0);
    }
  for (int k = 0; k < h; ++k) {
    const int r = topDown ? k : h - 1 - k;  // image row stored at file row k
    std::vector<uint8_t> row(size_t(rowBytes), 0);
    for (int c = 0; c < w; ++c) {
      if (bits == 24) {
        const auto p = bgr(c, r);
        row[size_t(3 * c)] = p[0];
        row[size_t(3 * c + 1)] = p[1];
        row[size_t(3 * c + 2)] = p[2];
      } else {
        const int v = index(c, r);
        const int bit = c * bits;
        row[size_t(bit / 8)] |= uint8_t(v << (8 - bits - bit % 8));
      }
    }
    b.insert(b.end(), row.begin(), row.end());
  }
  return b;
}

void writeFile(const std::string& path, const std::vector<uint8_t>& b) {
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(b.data()), std::streamsize(b.size()));
}

double grayOf(std::array<uint8_t, 3> bgr) {
  return (0.114 * bgr[0] + 0.587 * bgr[1] + 0.299 * bgr[2]) / 255;
}

// Expects InputError whose message contains `what`.
void expectInputError(const std::string& path, const std::string& what) {
  try {
    loadGrayImage(path);
    ADD_FAILURE() << path << ": no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    EXPECT_EQ(e.where(), path);
  }
}

}  // namespace

TEST(ImageLoad, PalettedBmpsOfOneFourAndEightBits) {
  // Odd widths make every row need padding; the palette is coloured so the gray formula shows.
  for (int bits : {1, 4, 8}) {
    const int colours = 1 << bits;
    std::vector<std::array<uint8_t, 3>> pal;
    for (int k = 0; k < colours; ++k)
      pal.push_back({uint8_t(k * 255 / (colours - 1)), uint8_t(255 - k * 200 / (colours - 1)),
                     uint8_t((k * 37) % 256)});
    const int w = 13, h = 7;
    auto idx = [&](int c, int r) { return (c + 3 * r) % colours; };
    const std::string path = tmp("pal" + std::to_string(bits) + ".bmp");
    writeFile(path, makeBmp(w, h, bits, pal, idx));
    const LoadedImage img = loadGrayImage(path);
    ASSERT_EQ(img.gray.cols, w);
    ASSERT_EQ(img.gray.rows, h);
    EXPECT_EQ(img.format, "bmp");
    for (int r = 0; r < h; ++r)
      for (int c = 0; c < w; ++c)
        EXPECT_NEAR(img.gray.at<float>(r, c), grayOf(pal[size_t(idx(c, r))]), 1e-5)
            << bits << " bit " << c << "," << r;
  }
}

TEST(ImageLoad, TwentyFourBitBottomUpAndTopDown) {
  auto bgr = [](int c, int r) {
    return std::array<uint8_t, 3>{uint8_t(20 * c), uint8_t(30 * r), uint8_t(200 - 10 * c)};
  };
  for (bool topDown : {false, true}) {
    const std::string path = tmp(topDown ? "td24.bmp" : "bu24.bmp");
    writeFile(path, makeBmp(5, 3, 24, {}, {}, bgr, topDown));
    const LoadedImage img = loadGrayImage(path);
    ASSERT_EQ(img.gray.cols, 5);
    ASSERT_EQ(img.gray.rows, 3);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 5; ++c) EXPECT_NEAR(img.gray.at<float>(r, c), grayOf(bgr(c, r)), 1e-5);
  }
}

TEST(ImageLoad, SixteenBitPngKeepsItsDepthResolution) {
  cv::Mat m(4, 256, CV_16UC1);
  for (int c = 0; c < 256; ++c)
    for (int r = 0; r < 4; ++r) m.at<uint16_t>(r, c) = uint16_t(30000 + c);  // steps of 1/65535
  const std::string path = tmp("g16.png");
  ASSERT_TRUE(cv::imwrite(path, m));
  const LoadedImage img = loadGrayImage(path);
  EXPECT_EQ(img.bitDepth, 16);
  for (int c = 0; c < 256; ++c) EXPECT_NEAR(img.gray.at<float>(1, c), (30000.0 + c) / 65535, 2e-7);
  // 256 distinct levels where an 8-bit image would have one or two.
  EXPECT_GT(img.gray.at<float>(0, 255) - img.gray.at<float>(0, 0), 250.0 / 65535);
}

TEST(ImageLoad, AlphaIsCompositedOverWhite) {
  cv::Mat m(1, 3, CV_8UC4);
  m.at<cv::Vec4b>(0, 0) = {0, 0, 0, 0};    // transparent black → white
  m.at<cv::Vec4b>(0, 1) = {0, 0, 0, 255};  // opaque black
  m.at<cv::Vec4b>(0, 2) = {0, 0, 0, 51};   // 20 % black
  const std::string path = tmp("alpha.png");
  ASSERT_TRUE(cv::imwrite(path, m));
  const LoadedImage img = loadGrayImage(path);
  EXPECT_NEAR(img.gray.at<float>(0, 0), 1.0, 1e-6);
  EXPECT_NEAR(img.gray.at<float>(0, 1), 0.0, 1e-6);
  EXPECT_NEAR(img.gray.at<float>(0, 2), 0.8, 1e-6);
}

TEST(ImageLoad, GrayFormulaIsOurs) {
  cv::Mat m(1, 1, CV_8UC3, cv::Scalar(10, 200, 90));  // B, G, R
  const cv::Mat g = grayFromDecoded(m);
  EXPECT_NEAR(g.at<float>(0, 0), (0.299 * 90 + 0.587 * 200 + 0.114 * 10) / 255, 1e-6);
}

TEST(ImageLoad, JpegAndTiff) {
  cv::Mat m(16, 24, CV_8UC3, cv::Scalar(128, 128, 128));
  for (const char* ext : {".jpg", ".tif"}) {
    const std::string path = tmp(std::string("plain") + ext);
    ASSERT_TRUE(cv::imwrite(path, m));
    const LoadedImage img = loadGrayImage(path);
    EXPECT_EQ(img.gray.cols, 24);
    EXPECT_EQ(img.gray.rows, 16);
    EXPECT_NEAR(img.gray.at<float>(8, 12), 128.0 / 255, 3.0 / 255) << ext;
  }
}

TEST(ImageLoad, BadFilesGiveOneClearError) {
  expectInputError(tmp("missing.png"), "cannot open");
  writeFile(tmp("empty.png"), {});
  expectInputError(tmp("empty.png"), "empty");
  writeFile(tmp("garbage.png"), {'h', 'e', 'l', 'l', 'o', ' ', 'w', 'o', 'r', 'l', 'd', '!'});
  expectInputError(tmp("garbage.png"), "unsupported image format");
  // Zero size.
  std::vector<uint8_t> z = makeBmp(4, 4, 24, {}, {}, [](int, int) {
    return std::array<uint8_t, 3>{1, 2, 3};
  });
  for (int k = 18; k < 22; ++k) z[size_t(k)] = 0;
  writeFile(tmp("zero.bmp"), z);
  expectInputError(tmp("zero.bmp"), "zero size");
  // Truncated BMP pixel data.
  std::vector<uint8_t> t = makeBmp(40, 40, 24, {}, {}, [](int, int) {
    return std::array<uint8_t, 3>{1, 2, 3};
  });
  t.resize(t.size() / 2);
  writeFile(tmp("trunc.bmp"), t);
  expectInputError(tmp("trunc.bmp"), "truncated");
  // Truncated PNG.
  cv::Mat m(64, 64, CV_8UC1);
  cv::randu(m, 0, 255);
  std::vector<uint8_t> png;
  cv::imencode(".png", m, png);
  png.resize(png.size() / 2);
  writeFile(tmp("trunc.png"), png);
  expectInputError(tmp("trunc.png"), "truncated PNG");
  std::vector<uint8_t> jpg;
  cv::imencode(".jpg", m, jpg);
  jpg.resize(jpg.size() - 40);
  writeFile(tmp("trunc.jpg"), jpg);
  expectInputError(tmp("trunc.jpg"), "truncated JPEG");
  // Unsupported BMP depth.
  std::vector<uint8_t> d = makeBmp(4, 4, 24, {}, {}, [](int, int) {
    return std::array<uint8_t, 3>{1, 2, 3};
  });
  d[28] = 7;
  writeFile(tmp("bits7.bmp"), d);
  expectInputError(tmp("bits7.bmp"), "bits per pixel");
}

TEST(ImageLoad, AbsurdHeaderIsRefusedBeforeDecoding) {
  // A 100k × 100k PNG header (a few bytes): refused from the header, nothing allocated.
  cv::Mat m(2, 2, CV_8UC1, cv::Scalar(9));
  std::vector<uint8_t> png;
  cv::imencode(".png", m, png);
  auto be = [&](size_t o, uint32_t v) {
    png[o] = uint8_t(v >> 24);
    png[o + 1] = uint8_t(v >> 16);
    png[o + 2] = uint8_t(v >> 8);
    png[o + 3] = uint8_t(v);
  };
  be(16, 100000);
  be(20, 100000);
  writeFile(tmp("huge.png"), png);
  expectInputError(tmp("huge.png"), "too large");
  // The same for a BMP whose header claims 100k × 100k.
  std::vector<uint8_t> b = makeBmp(2, 2, 24, {}, {}, [](int, int) {
    return std::array<uint8_t, 3>{1, 2, 3};
  });
  for (size_t o : {size_t(18), size_t(22)}) {
    b[o] = 0xA0;
    b[o + 1] = 0x86;
    b[o + 2] = 0x01;
    b[o + 3] = 0;
  }
  writeFile(tmp("huge.bmp"), b);
  expectInputError(tmp("huge.bmp"), "too large");
}
