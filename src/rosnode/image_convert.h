// sensor_msgs/Image → OpenCV: rgb8 / bgr8 colour as RGB, 16UC1 (millimetres) / 32FC1 (metres) depth;
// every other encoding is refused (REP 118 depth units; row padding and byte order handled).
#pragma once
#include <string>

#include <opencv2/core.hpp>
#include <sensor_msgs/Image.h>

namespace grasp::rosnode {

bool colour_encoding_supported(const std::string& encoding);  // rgb8, bgr8
bool depth_encoding_supported(const std::string& encoding);   // 16UC1, 32FC1

// The status / log line for a refused frame: "unsupported_encoding: TOPIC: colour encoding 'mono8',
// expected rgb8 or bgr8 (frame dropped)".
std::string unsupported_encoding_line(const std::string& topic, const std::string& encoding, bool depth);

// A new CV_8UC3 RGB image from an rgb8 / bgr8 message. Throws grasp::Error naming the topic for
// another encoding or a malformed message (size, step, data length).
cv::Mat colour_to_rgb(const sensor_msgs::Image& msg, const std::string& topic);

// A depth message's pixels as sent (a new CV_16UC1 or CV_32FC1, host byte order) and their unit.
struct DepthImage {
  cv::Mat raw;
  double metres_per_unit = 1.0;  // 0.001 for 16UC1 (mm), 1.0 for 32FC1 (m)
};
DepthImage depth_from_message(const sensor_msgs::Image& msg, const std::string& topic);

// Stamp as seconds (for pairing and logs).
inline double stamp_seconds(const sensor_msgs::Image& msg) { return msg.header.stamp.toSec(); }

}  // namespace grasp::rosnode
