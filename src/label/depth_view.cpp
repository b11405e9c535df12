// Depth images rendered for the eye.
#include "label/depth_view.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/check.h"
#include "data/image_io.h"

namespace grasp::label {

std::string depth_view_png(const std::filesystem::path& depth_file) {
  const cv::Mat depth = data::read_depth_image(depth_file);  // CV_32FC1 metres, NaN where missing
  std::vector<float> finite;
  for (int r = 0; r < depth.rows; ++r)
    for (int c = 0; c < depth.cols; ++c)
      if (const float v = depth.at<float>(r, c); std::isfinite(v)) finite.push_back(v);
  float lo = 0, hi = 1;
  if (!finite.empty()) {
    const auto at = [&](double q) {
      auto it = finite.begin() + static_cast<long>(q * double(finite.size() - 1));
      std::nth_element(finite.begin(), it, finite.end());
      return *it;
    };
    lo = at(0.02);
    hi = at(0.98);
  }
  const float span = hi > lo ? hi - lo : 1.0f;
  cv::Mat grey(depth.size(), CV_8UC1);
  cv::Mat missing(depth.size(), CV_8UC1, cv::Scalar(0));
  for (int r = 0; r < depth.rows; ++r)
    for (int c = 0; c < depth.cols; ++c) {
      const float v = depth.at<float>(r, c);
      missing.at<uchar>(r, c) = std::isfinite(v) ? 0 : 255;
      const float t = std::isfinite(v) ? std::clamp((hi - v) / span, 0.0f, 1.0f) : 0.0f;  // near = 1
      grey.at<uchar>(r, c) = static_cast<uchar>(std::lround(255 * t));
    }
  cv::Mat colour;
  cv::applyColorMap(grey, colour, cv::COLORMAP_VIRIDIS);
  colour.setTo(cv::Scalar(0, 0, 0), missing);
  std::vector<uchar> png;
  GRASP_RUNTIME_CHECK(cv::imencode(".png", colour, png), "depth view: cannot encode ", depth_file.string());
  return std::string(png.begin(), png.end());
}

}  // namespace grasp::label
