// Declared image sizes from PNG/TIFF/JPEG headers, and decompression bombs refused before decoding.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "common/check.h"
#include "common/image_header.h"
#include "data/image_io.h"
#include "support/scratch.h"
#include "support/error_of.h"

namespace {

using namespace grasp;
namespace fs = std::filesystem;

void write_bytes(const fs::path& file, const std::vector<uint8_t>& bytes) {
  std::ofstream(file, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

void put_be32(std::vector<uint8_t>& b, size_t at, uint32_t v) {
  for (int i = 0; i < 4; ++i) b[at + i] = uint8_t(v >> (24 - 8 * i));
}

// A PNG signature and IHDR declaring width x height, followed by junk instead of image data.
std::vector<uint8_t> png_bomb(uint32_t width, uint32_t height) {
  std::vector<uint8_t> b = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n', 0, 0, 0, 13, 'I', 'H', 'D', 'R'};
  b.resize(16 + 13 + 4 + 64, 0x5A);
  put_be32(b, 16, width);
  put_be32(b, 20, height);
  b[24] = 8, b[25] = 2, b[26] = b[27] = b[28] = 0;
  return b;
}

// A little-endian TIFF whose first IFD declares width x height (LONG entries) and nothing else.
std::vector<uint8_t> tiff_bomb(uint32_t width, uint32_t height) {
  std::vector<uint8_t> b = {'I', 'I', 42, 0, 8, 0, 0, 0, 2, 0};
  auto entry = [&](uint16_t tag, uint32_t v) {
    const uint8_t e[12] = {uint8_t(tag), uint8_t(tag >> 8), 4, 0, 1, 0, 0, 0,
                           uint8_t(v), uint8_t(v >> 8), uint8_t(v >> 16), uint8_t(v >> 24)};
    b.insert(b.end(), e, e + 12);
  };
  entry(256, width);
  entry(257, height);
  b.insert(b.end(), {0, 0, 0, 0});
  return b;
}

using grasp::testing::error_of;

}  // namespace

TEST(ImageHeader, DeclaredSizesOfRealEncodings) {
  grasp::testing::Scratch dir("image_header");
  const cv::Mat img(37, 53, CV_8UC3, cv::Scalar(10, 20, 30));
  for (const char* ext : {".png", ".tiff", ".jpg"}) {
    const fs::path f = dir.path() / (std::string("a") + ext);
    ASSERT_TRUE(cv::imwrite(f.string(), img));
    const auto d = read_declared_image_size(f);
    ASSERT_TRUE(d) << ext;
    EXPECT_EQ(d->width, 53u) << ext;
    EXPECT_EQ(d->height, 37u) << ext;
  }
  const fs::path depth = dir.path() / "d.tiff";
  ASSERT_TRUE(cv::imwrite(depth.string(), cv::Mat(480, 640, CV_32F, cv::Scalar(0.5))));
  ASSERT_TRUE(read_declared_image_size(depth));
  EXPECT_EQ(read_declared_image_size(depth)->width, 640u);
  const fs::path text = dir.path() / "t.txt";
  write_bytes(text, {'h', 'e', 'l', 'l', 'o'});
  EXPECT_FALSE(read_declared_image_size(text));
}

TEST(ImageHeader, BombsAreRefusedBeforeDecodingWithTheDeclaredSize) {
  grasp::testing::Scratch dir("image_bomb");
  const fs::path png = dir.path() / "bomb.png", tiff = dir.path() / "bomb.tiff";
  write_bytes(png, png_bomb(100000, 100000));
  write_bytes(tiff, tiff_bomb(200000, 300000));
  std::string e = error_of([&] { data::read_rgb_image(png); });
  EXPECT_NE(e.find("bomb.png: the header declares 100000 x 100000 pixels, more than the cap of 134217728"),
            std::string::npos)
      << e;
  e = error_of([&] { data::read_depth_image(tiff); });
  EXPECT_NE(e.find("bomb.tiff: the header declares 200000 x 300000 pixels"), std::string::npos) << e;
  write_bytes(png, png_bomb(0, 10));
  EXPECT_NE(error_of([&] { check_image_size_before_decoding(png); }).find("empty image (0 x 10)"), std::string::npos);
}

TEST(ImageHeader, TheCapIsConfigurable) {
  grasp::testing::Scratch dir("image_cap");
  const fs::path f = dir.path() / "small.png";
  ASSERT_TRUE(cv::imwrite(f.string(), cv::Mat(10, 10, CV_8UC3, cv::Scalar(1, 2, 3))));
  EXPECT_NO_THROW(data::read_rgb_image(f));
  ::setenv("GRASP_MAX_IMAGE_PIXELS", "99", 1);
  const std::string e = error_of([&] { data::read_rgb_image(f); });
  ::setenv("GRASP_MAX_IMAGE_PIXELS", "12x", 1);
  const std::string bad = error_of([] { max_image_pixels(); });
  ::unsetenv("GRASP_MAX_IMAGE_PIXELS");
  EXPECT_NE(e.find("10 x 10 pixels, more than the cap of 99"), std::string::npos) << e;
  EXPECT_NE(bad.find("GRASP_MAX_IMAGE_PIXELS: expected a positive integer, got '12x'"), std::string::npos) << bad;
  EXPECT_EQ(max_image_pixels(), uint64_t(1) << 27);
}
