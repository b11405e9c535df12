// Image decoding with OpenCV plus the checks that turn silent empty results into named errors.
#include "data/image_io.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/check.h"

namespace grasp::data {
namespace {

void check_exists(const std::filesystem::path& file, const char* what) {
  std::error_code ec;
  GRASP_CHECK(std::filesystem::is_regular_file(file, ec), "read ", what, ": expected an image file ", file.string(),
              ", got a missing path");
}

}  // namespace

cv::Mat read_rgb_image(const std::filesystem::path& file) {
  check_exists(file, "rgb");
  cv::Mat bgr = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
  GRASP_CHECK(!bgr.empty(), "read rgb: ", file.string(),
              ": expected a decodable 8-bit colour image, got a truncated or corrupt file");
  GRASP_CHECK(bgr.depth() == CV_8U, "read rgb: ", file.string(), ": expected 8-bit channels, got OpenCV depth ",
              bgr.depth());
  cv::Mat rgb;
  switch (bgr.channels()) {
    case 1: cv::cvtColor(bgr, rgb, cv::COLOR_GRAY2RGB); break;
    case 3: cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB); break;
    case 4: cv::cvtColor(bgr, rgb, cv::COLOR_BGRA2RGB); break;
    default: GRASP_FAIL("read rgb: ", file.string(), ": expected 1, 3 or 4 channels, got ", bgr.channels());
  }
  return rgb;
}

cv::Mat read_depth_image(const std::filesystem::path& file) {
  check_exists(file, "depth");
  cv::Mat raw = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
  GRASP_CHECK(!raw.empty(), "read depth: ", file.string(),
              ": expected a decodable single-channel depth image, got a truncated or corrupt file");
  GRASP_CHECK(raw.channels() == 1, "read depth: ", file.string(), ": expected 1 channel, got ", raw.channels());
  cv::Mat depth;
  switch (raw.depth()) {
    case CV_32F: depth = raw; break;
    case CV_64F: raw.convertTo(depth, CV_32F); break;
    case CV_16U: raw.convertTo(depth, CV_32F, 1.0 / 1000.0); break;
    default: GRASP_FAIL("read depth: ", file.string(), ": expected float32/float64/uint16 pixels, got OpenCV depth ",
                        raw.depth());
  }
  return depth;
}

}  // namespace grasp::data
