// Depth validity: counting missing pixels, the valid-fraction check and the reference fill.
#include "data/depth_validity.h"

#include <cmath>
#include <cstdio>

#include "common/check.h"
#include "data/depth_fill.h"

namespace grasp::data {

namespace {
std::string percent(double f) {
  char text[32];
  std::snprintf(text, sizeof text, f > 0 && f < 0.001 ? "%.4f %%" : "%.1f %%", 100.0 * f);
  return text;
}
}  // namespace

DepthValidity measure_depth_validity(const cv::Mat& depth) {
  GRASP_CHECK(depth.type() == CV_32FC1, "depth validity: expected a CV_32FC1 depth image, got OpenCV type ", depth.type());
  DepthValidity v;
  v.pixels = static_cast<int64_t>(depth.total());
  for (int r = 0; r < depth.rows; ++r) {
    const float* d = depth.ptr<float>(r);
    for (int c = 0; c < depth.cols; ++c) {
      if (!std::isfinite(d[c])) ++v.nonfinite;
      else if (d[c] < 0.0f) ++v.negative;
    }
  }
  return v;
}

cv::Mat invalid_depth_mask(const cv::Mat& depth) {
  GRASP_CHECK(depth.type() == CV_32FC1, "depth validity: expected a CV_32FC1 depth image, got OpenCV type ", depth.type());
  cv::Mat mask(depth.size(), CV_8U);
  for (int r = 0; r < depth.rows; ++r) {
    const float* d = depth.ptr<float>(r);
    uint8_t* m = mask.ptr<uint8_t>(r);
    for (int c = 0; c < depth.cols; ++c) m[c] = (!std::isfinite(d[c]) || d[c] < 0.0f) ? 255 : 0;
  }
  return mask;
}

std::string repair_depth(cv::Mat& depth, const std::string& file, double min_valid_fraction) {
  const DepthValidity v = measure_depth_validity(depth);
  if (v.missing() == 0) return "";
  const double valid = v.valid_fraction();
  std::string kinds = v.nonfinite ? str_cat(v.nonfinite, " NaN/Inf") : "";
  if (v.negative) kinds += str_cat(kinds.empty() ? "" : ", ", v.negative, " negative");
  const std::string counts = str_cat(v.missing(), " of ", v.pixels, " pixels missing: ", kinds);
  GRASP_CHECK(valid >= min_valid_fraction && (valid > 0 || min_valid_fraction <= 0), "depth: ", file, ": ",
              percent(valid), " of the pixels are valid depth, expected at least ", percent(min_valid_fraction),
              " (", counts, "; threshold: data.min_valid_depth / --min-valid-depth)");
  if (valid == 0) {
    depth = cv::Mat::zeros(depth.size(), CV_32FC1);
    return str_cat("depth: ", file, ": no valid pixel (", counts, "), set to 0 (this model reads no depth)");
  }
  depth = fill_depth_inpaint(depth, invalid_depth_mask(depth));  // keeps every valid pixel exactly
  return str_cat("depth: ", file, ": ", percent(1.0 - valid), " missing (", counts, "), filled by inpainting");
}

}  // namespace grasp::data
