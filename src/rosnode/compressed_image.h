// sensor_msgs/CompressedImage → sensor_msgs/Image with OpenCV (Debian ships no compressed
// image_transport plugin): colour as the `compressed` transport sends it (JPEG / PNG), depth as the
// `compressedDepth` transport does (a 12-byte header, then a PNG; 32FC1 as quantised inverse depth).
#pragma once
#include <string>

#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>

namespace grasp::rosnode {

// A bgr8 image. Throws grasp::Error naming the topic for empty data or bytes OpenCV cannot decode.
sensor_msgs::Image decode_compressed_colour(const sensor_msgs::CompressedImage& msg, const std::string& topic);

// A 16UC1 or 32FC1 image, as the format's first word says ("16UC1; compressedDepth png",
// "32FC1; compressedDepth"); 32FC1 pixels are depth = A / (v - B) with (A, B) from the header, and
// NaN where v = 0. Throws grasp::Error for another format, a short header or an undecodable PNG.
sensor_msgs::Image decode_compressed_depth(const sensor_msgs::CompressedImage& msg, const std::string& topic);

}  // namespace grasp::rosnode
