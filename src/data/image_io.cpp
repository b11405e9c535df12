// Image decoding with OpenCV plus the checks that turn silent empty results into named errors.
#include "data/image_io.h"

#include <limits>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/check.h"
#include "common/image_header.h"

namespace grasp::data {
namespace {

// The file exists and its declared size is below the decoding cap (a decompression bomb is refused here).
void check_exists(const std::filesystem::path& file, const char* what) {
  std::error_code ec;
  GRASP_CHECK(std::filesystem::is_regular_file(file, ec), "read ", what, ": expected an image file ", file.string(),
              ", got a missing path");
  check_image_size_before_decoding(file);
}

}  // namespace

cv::Mat read_rgb_image(const std::filesystem::path& file, std::string* note) {
  check_exists(file, "rgb");
  cv::Mat bgr = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
  GRASP_CHECK(!bgr.empty(), "read rgb: ", file.string(),
              ": expected a decodable 8-bit colour image, got a truncated or corrupt file");
  GRASP_CHECK(bgr.depth() == CV_8U, "read rgb: ", file.string(), ": expected an 8-bit colour image, got ",
              pixel_format_text(bgr),
              bgr.channels() == 1 ? ": this looks like a depth image (give it as the depth file)"
                                  : " (convert it to 8 bits per channel)");
  cv::Mat rgb;
  std::string converted;
  switch (bgr.channels()) {
    case 1: cv::cvtColor(bgr, rgb, cv::COLOR_GRAY2RGB); converted = "a grey image, its value copied to R, G and B"; break;
    case 3: cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB); break;
    case 4: cv::cvtColor(bgr, rgb, cv::COLOR_BGRA2RGB); converted = "a 4-channel image, its alpha dropped"; break;
    default:
      GRASP_FAIL("read rgb: ", file.string(), ": expected 1 (grey), 3 (colour) or 4 (colour + alpha) channels, got ",
                 bgr.channels());
  }
  if (note) *note = converted.empty() ? "" : str_cat("rgb: ", file.string(), ": ", converted);
  return rgb;
}

std::string pixel_format_text(const cv::Mat& image) {
  std::string type;
  switch (image.depth()) {
    case CV_8U: type = "8-bit"; break;
    case CV_8S: type = "signed 8-bit"; break;
    case CV_16U: type = "16-bit"; break;
    case CV_16S: type = "signed 16-bit"; break;
    case CV_32S: type = "32-bit integer"; break;
    case CV_32F: type = "32-bit float"; break;
    case CV_64F: type = "64-bit float"; break;
    default: type = "16-bit float"; break;
  }
  const int c = image.channels();
  return str_cat(type[0] == '8' ? "an " : "a ", type, " ", c == 1 ? std::string("single-channel") : str_cat(c, "-channel"), " image");
}

cv::Mat read_depth_image(const std::filesystem::path& file) {
  check_exists(file, "depth");
  cv::Mat raw = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
  GRASP_CHECK(!raw.empty(), "read depth: ", file.string(),
              ": expected a decodable single-channel depth image, got a truncated or corrupt file");
  return depth_to_metres(raw, file.string());
}

cv::Mat depth_to_metres(const cv::Mat& raw, const std::string& what) {
  GRASP_CHECK(raw.channels() == 1, "read depth: ", what, ": expected a single-channel depth image, got ",
              pixel_format_text(raw), raw.depth() == CV_8U ? ": this looks like a colour image (give it as the RGB file)" : "");
  cv::Mat depth;
  switch (raw.depth()) {
    case CV_32F: depth = raw.clone(); break;
    case CV_64F: raw.convertTo(depth, CV_32F); break;
    case CV_16U:  // millimetres; 0 is a depth camera's "no return": missing (NaN), filled later
      raw.convertTo(depth, CV_32F, 1.0 / 1000.0);
      depth.setTo(std::numeric_limits<float>::quiet_NaN(), raw == 0);
      break;
    default:
      GRASP_FAIL("read depth: ", what, ": expected a depth image of float metres or 16-bit millimetres, got ",
                 pixel_format_text(raw), raw.depth() == CV_8U ? " (8-bit pixels are no depth: a colour or grey picture?)" : "");
  }
  return depth;
}

}  // namespace grasp::data
