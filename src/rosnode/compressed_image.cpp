// CompressedImage decoding: colour through cv_bridge (imdecode), compressedDepth's header and PNG here.
#include "rosnode/compressed_image.h"

#include <cmath>
#include <cstring>
#include <limits>

#include <cv_bridge/cv_bridge.h>
#include <opencv2/imgcodecs.hpp>

#include "common/check.h"

namespace grasp::rosnode {

sensor_msgs::Image decode_compressed_colour(const sensor_msgs::CompressedImage& msg, const std::string& topic) {
  GRASP_CHECK(!msg.data.empty(), topic, ": expected compressed image bytes, got none");
  cv_bridge::CvImagePtr img;
  try {
    img = cv_bridge::toCvCopy(msg, "bgr8");
  } catch (const std::exception& e) {
    GRASP_FAIL(topic, ": cannot decode the compressed image (format '", msg.format, "'): ", e.what());
  }
  GRASP_CHECK(img && !img->image.empty(), topic, ": cannot decode the compressed image (format '", msg.format, "')");
  sensor_msgs::Image out;
  img->toImageMsg(out);
  out.header = msg.header;
  return out;
}

sensor_msgs::Image decode_compressed_depth(const sensor_msgs::CompressedImage& msg, const std::string& topic) {
  const std::string encoding = msg.format.substr(0, msg.format.find(';'));
  GRASP_CHECK(encoding == "16UC1" || encoding == "32FC1", topic, ": expected a compressedDepth format '16UC1; ...' or ",
              "'32FC1; ...', got '", msg.format, "'");
  constexpr size_t kHeader = 12;  // int32 format, float32 depth quantisation A, B
  GRASP_CHECK(msg.data.size() > kHeader, topic, ": expected a compressedDepth header of ", kHeader,
              " bytes and a PNG, got ", msg.data.size(), " bytes");
  float quant[2];
  std::memcpy(quant, msg.data.data() + 4, sizeof quant);
  const cv::Mat bytes(1, int(msg.data.size() - kHeader), CV_8UC1, const_cast<uint8_t*>(msg.data.data() + kHeader));
  const cv::Mat png = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  GRASP_CHECK(!png.empty() && png.type() == CV_16UC1, topic, ": expected a 16-bit one-channel PNG after the ",
              "compressedDepth header, got ", png.empty() ? std::string("bytes OpenCV cannot decode") : "another image");
  cv::Mat depth;
  if (encoding == "16UC1") {
    depth = png;
  } else {
    GRASP_CHECK(std::isfinite(quant[0]) && std::isfinite(quant[1]) && quant[0] != 0, topic,
                ": expected a finite, non-zero depth quantisation in the compressedDepth header, got A = ", quant[0],
                ", B = ", quant[1]);
    depth.create(png.size(), CV_32FC1);
    for (int r = 0; r < png.rows; ++r) {
      const uint16_t* in = png.ptr<uint16_t>(r);
      float* out = depth.ptr<float>(r);
      for (int c = 0; c < png.cols; ++c)
        out[c] = in[c] ? quant[0] / (float(in[c]) - quant[1]) : std::numeric_limits<float>::quiet_NaN();
    }
  }
  sensor_msgs::Image out;
  cv_bridge::CvImage(msg.header, encoding, depth).toImageMsg(out);
  return out;
}

}  // namespace grasp::rosnode
