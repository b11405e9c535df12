// Image message decoding: checks the layout, copies row by row (step may pad), swaps foreign byte order.
#include "rosnode/image_convert.h"

#include <algorithm>
#include <bit>
#include <cstring>

#include <opencv2/imgproc.hpp>

#include "common/check.h"

namespace grasp::rosnode {
namespace {

// The message's pixels as a new Mat of `type` (1-, 2- or 4-byte elements), rows unpadded, host order.
cv::Mat copy_pixels(const sensor_msgs::Image& msg, const std::string& topic, int type) {
  GRASP_CHECK(msg.width > 0 && msg.height > 0, topic, ": expected a non-empty image, got ", msg.width, " x ",
              msg.height);
  GRASP_CHECK(msg.width <= 16384 && msg.height <= 16384, topic, ": expected at most 16384 x 16384 pixels, got ",
              msg.width, " x ", msg.height);
  const size_t row_bytes = size_t(msg.width) * CV_ELEM_SIZE(type);
  GRASP_CHECK(msg.step >= row_bytes, topic, ": expected a row step of at least ", row_bytes, " bytes for ", msg.width,
              " pixels of ", msg.encoding, ", got ", msg.step);
  GRASP_CHECK(msg.data.size() >= size_t(msg.step) * msg.height, topic, ": expected ", size_t(msg.step) * msg.height,
              " bytes of data (step ", msg.step, " x height ", msg.height, "), got ", msg.data.size());
  cv::Mat out(int(msg.height), int(msg.width), type);
  for (int r = 0; r < out.rows; ++r) std::memcpy(out.ptr(r), msg.data.data() + size_t(r) * msg.step, row_bytes);
  const size_t elem = CV_ELEM_SIZE1(type);
  const bool host_big = std::endian::native == std::endian::big;
  if (elem > 1 && bool(msg.is_bigendian) != host_big) {
    for (int r = 0; r < out.rows; ++r) {
      uint8_t* p = out.ptr(r);
      for (size_t i = 0; i + elem <= row_bytes; i += elem) std::reverse(p + i, p + i + elem);
    }
  }
  return out;
}

}  // namespace

bool colour_encoding_supported(const std::string& encoding) { return encoding == "rgb8" || encoding == "bgr8"; }
bool depth_encoding_supported(const std::string& encoding) { return encoding == "16UC1" || encoding == "32FC1"; }

std::string unsupported_encoding_line(const std::string& topic, const std::string& encoding, bool depth) {
  return str_cat("unsupported_encoding: ", topic, ": ", depth ? "depth" : "colour", " encoding '", encoding,
                 "', expected ", depth ? "16UC1 (mm) or 32FC1 (m)" : "rgb8 or bgr8", " (frame dropped)");
}

cv::Mat colour_to_rgb(const sensor_msgs::Image& msg, const std::string& topic) {
  GRASP_CHECK(colour_encoding_supported(msg.encoding), unsupported_encoding_line(topic, msg.encoding, false));
  cv::Mat img = copy_pixels(msg, topic, CV_8UC3);
  if (msg.encoding == "bgr8") cv::cvtColor(img, img, cv::COLOR_BGR2RGB);
  return img;
}

DepthImage depth_from_message(const sensor_msgs::Image& msg, const std::string& topic) {
  GRASP_CHECK(depth_encoding_supported(msg.encoding), unsupported_encoding_line(topic, msg.encoding, true));
  DepthImage d;
  if (msg.encoding == "16UC1") {
    d.raw = copy_pixels(msg, topic, CV_16UC1);
    d.metres_per_unit = 0.001;
  } else {
    d.raw = copy_pixels(msg, topic, CV_32FC1);
    d.metres_per_unit = 1.0;
  }
  return d;
}

}  // namespace grasp::rosnode
