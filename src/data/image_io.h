// Decoding dataset images: RGB PNGs as [H, W, 3] uint8 RGB, float32 depth TIFFs as [H, W] metres.
#pragma once
#include <filesystem>
#include <string>

#include <opencv2/core.hpp>

namespace grasp::data {

// Reads an 8-bit colour image (PNG, JPEG...) and returns it as CV_8UC3 in RGB order (not BGR).
// Throws grasp::Error naming the file when it is missing, unreadable, truncated or not 8-bit. A grey
// (1-channel) or BGRA (4-channel) image is converted; `note`, when given, says so ("" otherwise).
cv::Mat read_rgb_image(const std::filesystem::path& file, std::string* note = nullptr);

// Reads a single-channel depth image (float32 TIFF in metres; 16-bit PNGs are taken as mm, their 0
// "no return" as NaN) and returns CV_32FC1 in metres. Throws grasp::Error naming the file when
// missing or unreadable. Missing pixels are left for data/depth_validity.h.
cv::Mat read_depth_image(const std::filesystem::path& file);

// The same decoding for a depth image already in memory (a ROS message, a decoded file): float32 or
// float64 metres, or 16-bit millimetres with 0 ("no return") as NaN, to a new CV_32FC1 in metres.
// `what` names the source in the error for any other pixel type or channel count.
cv::Mat depth_to_metres(const cv::Mat& raw, const std::string& what);

// "a 32-bit float single-channel image": an image's pixel type in words, for error messages.
std::string pixel_format_text(const cv::Mat& image);

}  // namespace grasp::data
