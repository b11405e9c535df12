// ImageInput: the raw or compressed subscription, the decoding, the encoding gate.
#include "rosnode/image_input.h"

#include <exception>

#include "rosnode/compressed_image.h"
#include "rosnode/image_convert.h"

namespace grasp::rosnode {

void ImageInput::subscribe(ros::NodeHandle& nh, const std::string& base_topic, uint32_t queue_size) {
  unsubscribe();
  topic_ = nh.resolveName(base_topic);
  // Latency first: no Nagle delay on the image connections.
  const ros::TransportHints tcp = ros::TransportHints().tcpNoDelay();
  if (transport_ == Transport::kRaw) {
    image_transport::ImageTransport it(nh);
    raw_sub_ = it.subscribe(topic_, queue_size, &ImageInput::on_raw, this, image_transport::TransportHints("raw", tcp));
  } else {
    compressed_sub_ = nh.subscribe(topic_ + (depth_ ? "/compressedDepth" : "/compressed"), queue_size,
                                   &ImageInput::on_compressed, this, tcp);
  }
}

void ImageInput::unsubscribe() {
  raw_sub_.shutdown();
  compressed_sub_.shutdown();
}

void ImageInput::on_raw(const sensor_msgs::ImageConstPtr& msg) {
  ++received_;
  const bool ok = depth_ ? depth_encoding_supported(msg->encoding) : colour_encoding_supported(msg->encoding);
  if (!ok) return refuse_(topic_, unsupported_encoding_line(topic_, msg->encoding, depth_));
  signalMessage(msg);
}

void ImageInput::on_compressed(const sensor_msgs::CompressedImageConstPtr& msg) {
  ++received_;
  const std::string topic = topic_ + (depth_ ? "/compressedDepth" : "/compressed");
  sensor_msgs::ImagePtr image;
  try {
    image = boost::make_shared<sensor_msgs::Image>(depth_ ? decode_compressed_depth(*msg, topic)
                                                          : decode_compressed_colour(*msg, topic));
  } catch (const std::exception& e) {
    return refuse_(topic, std::string("bad_frame: ") + e.what());
  }
  signalMessage(image);
}

}  // namespace grasp::rosnode
