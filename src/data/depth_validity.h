// Missing depth pixels (NaN, Inf, negative): counted, refused below a valid fraction, filled as the reference does.
#pragma once
#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

namespace grasp::data {

// Counts of a depth image's pixels that cannot be depth. A float image's 0 is a value, as in the
// reference's TIFFs (a 16-bit image's 0, "no return", is read as NaN: data/image_io.h).
struct DepthValidity {
  int64_t pixels = 0;
  int64_t nonfinite = 0;  // NaN or +-Inf
  int64_t negative = 0;
  int64_t missing() const { return nonfinite + negative; }
  double valid_fraction() const { return pixels == 0 ? 0.0 : double(pixels - missing()) / double(pixels); }
};

DepthValidity measure_depth_validity(const cv::Mat& depth);  // depth: [H, W] CV_32FC1
cv::Mat invalid_depth_mask(const cv::Mat& depth);            // CV_8U [H, W], 255 = NaN, Inf or negative

// The default of data.min_valid_depth / --min-valid-depth: below 1 % valid pixels an image is refused.
inline constexpr double kDefaultMinValidDepth = 0.01;

// Makes a decoded depth image ([H, W] CV_32FC1 metres) safe to read as depth. Every valid pixel stays
// exactly as it was. With missing pixels: a valid fraction below `min_valid_fraction` is an error
// naming `file` and the fraction found; otherwise the missing pixels are filled with the reference
// inpaint (fill_depth_inpaint) and a one-line warning is returned. With no valid pixel at all and
// min_valid_fraction <= 0 (a model that reads no depth) the image becomes 0 everywhere. Returns ""
// when every pixel is valid (the image is not touched).
std::string repair_depth(cv::Mat& depth, const std::string& file, double min_valid_fraction);

}  // namespace grasp::data
