// CompressedImage decoding: JPEG / PNG colour, compressedDepth 16UC1 and 32FC1 (header + PNG, as the
// compressed_depth transport's format describes it: inverse depth v = A / d + B), refusals.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include <opencv2/imgcodecs.hpp>

#include "common/check.h"
#include "rosnode/compressed_image.h"

namespace {

using namespace grasp::rosnode;

sensor_msgs::CompressedImage depth_message(const cv::Mat& png16, const std::string& format, float a, float b) {
  std::vector<uint8_t> png;
  EXPECT_TRUE(cv::imencode(".png", png16, png));
  sensor_msgs::CompressedImage m;
  m.format = format;
  m.data.resize(12 + png.size());
  const int32_t fmt = 0;  // PNG
  const float q[2] = {a, b};
  std::memcpy(m.data.data(), &fmt, 4);
  std::memcpy(m.data.data() + 4, q, 8);
  std::memcpy(m.data.data() + 12, png.data(), png.size());
  return m;
}

TEST(CompressedImage, ColourPngDecodesToTheSamePixels) {
  cv::Mat bgr(4, 5, CV_8UC3);
  cv::randu(bgr, 0, 255);
  sensor_msgs::CompressedImage m;
  m.format = "bgr8; png compressed bgr8";
  ASSERT_TRUE(cv::imencode(".png", bgr, m.data));
  const sensor_msgs::Image out = decode_compressed_colour(m, "/c/compressed");
  ASSERT_EQ(out.encoding, "bgr8");
  ASSERT_EQ(out.width, 5u);
  ASSERT_EQ(out.height, 4u);
  for (int r = 0; r < 4; ++r) EXPECT_EQ(std::memcmp(out.data.data() + r * out.step, bgr.ptr(r), 15), 0);
  m.data = {1, 2, 3};
  EXPECT_THROW(decode_compressed_colour(m, "/c/compressed"), grasp::Error);
  m.data.clear();
  EXPECT_THROW(decode_compressed_colour(m, "/c/compressed"), grasp::Error);
}

TEST(CompressedImage, CompressedDepthMillimetresAndInverseMetres) {
  cv::Mat mm(3, 4, CV_16UC1);
  for (int i = 0; i < 12; ++i) mm.at<uint16_t>(i / 4, i % 4) = uint16_t(500 + 37 * i);
  sensor_msgs::Image out = decode_compressed_depth(depth_message(mm, "16UC1; compressedDepth png", 0, 0), "/d");
  ASSERT_EQ(out.encoding, "16UC1");
  for (int i = 0; i < 12; ++i) {
    uint16_t v;
    std::memcpy(&v, out.data.data() + (i / 4) * out.step + (i % 4) * 2, 2);
    EXPECT_EQ(v, mm.at<uint16_t>(i / 4, i % 4));
  }
  // 32FC1: quantised inverse depth, 0 = no return (NaN).
  const float a = 100.0f, b = -5.0f;  // v = a / d + b... stored as v; d = a / (v - b)
  cv::Mat inv(1, 3, CV_16UC1);
  inv.at<uint16_t>(0, 0) = 0;
  inv.at<uint16_t>(0, 1) = 95;   // d = 100 / 100 = 1 m
  inv.at<uint16_t>(0, 2) = 195;  // d = 0.5 m
  out = decode_compressed_depth(depth_message(inv, "32FC1; compressedDepth", a, b), "/d");
  ASSERT_EQ(out.encoding, "32FC1");
  float d[3];
  std::memcpy(d, out.data.data(), sizeof d);
  EXPECT_TRUE(std::isnan(d[0]));
  EXPECT_FLOAT_EQ(d[1], 1.0f);
  EXPECT_FLOAT_EQ(d[2], 0.5f);
  EXPECT_THROW(decode_compressed_depth(depth_message(inv, "8UC1; compressedDepth", a, b), "/d"), grasp::Error);
  sensor_msgs::CompressedImage shorty;
  shorty.format = "16UC1; compressedDepth png";
  shorty.data = {0, 0, 0};
  EXPECT_THROW(decode_compressed_depth(shorty, "/d"), grasp::Error);
}

}  // namespace
