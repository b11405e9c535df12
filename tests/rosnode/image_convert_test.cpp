// sensor_msgs/Image decoding: rgb8/bgr8 to RGB, 16UC1/32FC1 depth with their units, padded rows,
// foreign byte order, and the refusal of every other encoding or a malformed message.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "rosnode/image_convert.h"
#include "support/error_of.h"

namespace {

using namespace grasp::rosnode;
using grasp::testing::error_of;

sensor_msgs::Image message(const std::string& encoding, int w, int h, int bytes_per_pixel, int pad = 0) {
  sensor_msgs::Image m;
  m.encoding = encoding;
  m.width = w;
  m.height = h;
  m.step = w * bytes_per_pixel + pad;
  m.is_bigendian = 0;
  m.data.assign(size_t(m.step) * h, 0xEE);  // padding bytes that must not leak into the image
  return m;
}

TEST(ImageConvert, Rgb8IsCopiedAndBgr8SwappedEvenWithPaddedRows) {
  for (const std::string enc : {"rgb8", "bgr8"}) {
    sensor_msgs::Image m = message(enc, 3, 2, 3, /*pad=*/5);
    for (int r = 0; r < 2; ++r)
      for (int c = 0; c < 3; ++c)
        for (int k = 0; k < 3; ++k) m.data[r * m.step + c * 3 + k] = uint8_t(100 * k + 10 * r + c);
    const cv::Mat rgb = colour_to_rgb(m, "/cam");
    ASSERT_EQ(rgb.type(), CV_8UC3);
    ASSERT_EQ(rgb.cols, 3);
    ASSERT_EQ(rgb.rows, 2);
    for (int r = 0; r < 2; ++r)
      for (int c = 0; c < 3; ++c)
        for (int k = 0; k < 3; ++k) {
          const int sent = enc == "rgb8" ? k : 2 - k;  // bgr8: the message's channel 2 is red
          EXPECT_EQ(rgb.at<cv::Vec3b>(r, c)[k], uint8_t(100 * sent + 10 * r + c)) << enc << " " << r << c << k;
        }
  }
}

TEST(ImageConvert, Depth16uc1IsMillimetresAnd32fc1Metres) {
  sensor_msgs::Image m16 = message("16UC1", 2, 1, 2);
  const uint16_t mm[2] = {1234, 0};
  std::memcpy(m16.data.data(), mm, sizeof mm);
  const DepthImage d16 = depth_from_message(m16, "/depth");
  ASSERT_EQ(d16.raw.type(), CV_16UC1);
  EXPECT_EQ(d16.raw.at<uint16_t>(0, 0), 1234);
  EXPECT_EQ(d16.raw.at<uint16_t>(0, 1), 0);
  EXPECT_EQ(d16.metres_per_unit, 0.001);

  sensor_msgs::Image m32 = message("32FC1", 2, 1, 4);
  const float m[2] = {0.75f, std::nanf("")};
  std::memcpy(m32.data.data(), m, sizeof m);
  const DepthImage d32 = depth_from_message(m32, "/depth");
  ASSERT_EQ(d32.raw.type(), CV_32FC1);
  EXPECT_EQ(d32.raw.at<float>(0, 0), 0.75f);
  EXPECT_TRUE(std::isnan(d32.raw.at<float>(0, 1)));
  EXPECT_EQ(d32.metres_per_unit, 1.0);
}

TEST(ImageConvert, BigEndianDepthIsSwappedToHostOrder) {
  sensor_msgs::Image m = message("16UC1", 1, 1, 2);
  m.is_bigendian = 1;
  m.data = {0x04, 0xD2};  // 1234 big-endian
  EXPECT_EQ(depth_from_message(m, "/depth").raw.at<uint16_t>(0, 0), 1234);
  sensor_msgs::Image f = message("32FC1", 1, 1, 4);
  f.is_bigendian = 1;
  f.data = {0x3F, 0x40, 0x00, 0x00};  // 0.75f big-endian
  EXPECT_EQ(depth_from_message(f, "/depth").raw.at<float>(0, 0), 0.75f);
}

TEST(ImageConvert, OtherEncodingsAreRefusedNamingTopicAndEncoding) {
  for (const std::string enc : {"mono8", "rgba8", "bgra8", "mono16", "yuv422", "8UC3"}) {
    EXPECT_FALSE(colour_encoding_supported(enc)) << enc;
    const std::string e = error_of([&] { colour_to_rgb(message(enc, 2, 2, 3), "/camera/color/image_raw"); });
    EXPECT_EQ(e.rfind("unsupported_encoding: /camera/color/image_raw: colour encoding '" + enc + "'", 0), 0u) << e;
  }
  for (const std::string enc : {"mono16", "16SC1", "32FC3", "64FC1", "rgb8"}) {
    EXPECT_FALSE(depth_encoding_supported(enc)) << enc;
    const std::string e = error_of([&] { depth_from_message(message(enc, 2, 2, 2), "/d"); });
    EXPECT_EQ(e.rfind("unsupported_encoding: /d: depth encoding '" + enc + "'", 0), 0u) << e;
  }
  EXPECT_TRUE(colour_encoding_supported("rgb8") && colour_encoding_supported("bgr8"));
  EXPECT_TRUE(depth_encoding_supported("16UC1") && depth_encoding_supported("32FC1"));
}

TEST(ImageConvert, MalformedMessagesAreErrorsNotCrashes) {
  sensor_msgs::Image short_data = message("rgb8", 4, 4, 3);
  short_data.data.resize(10);
  EXPECT_NE(error_of([&] { colour_to_rgb(short_data, "/c"); }).find("bytes of data"), std::string::npos);
  sensor_msgs::Image small_step = message("32FC1", 4, 4, 4);
  small_step.step = 8;
  EXPECT_NE(error_of([&] { depth_from_message(small_step, "/d"); }).find("row step"), std::string::npos);
  sensor_msgs::Image empty = message("rgb8", 0, 0, 3);
  EXPECT_NE(error_of([&] { colour_to_rgb(empty, "/c"); }).find("non-empty"), std::string::npos);
}

}  // namespace
