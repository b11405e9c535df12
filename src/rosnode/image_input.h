// One image input of the node as a message_filters source: raw sensor_msgs/Image through
// image_transport, or sensor_msgs/CompressedImage (TOPIC/compressed, TOPIC/compressedDepth) decoded
// with OpenCV; either way the synchroniser downstream sees sensor_msgs/Image. Frames of an encoding
// the node cannot use are refused here (the `refuse` callback) and never reach the synchroniser.
#pragma once
#include <functional>
#include <string>

#include <image_transport/image_transport.h>
#include <message_filters/simple_filter.h>
#include <ros/ros.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>

#include "rosnode/node_config.h"

namespace grasp::rosnode {

class ImageInput : public message_filters::SimpleFilter<sensor_msgs::Image> {
 public:
  // (resolved topic, encoding or a decoding error's line, is depth)
  using Refuse = std::function<void(const std::string& topic, const std::string& line)>;
  ImageInput(bool depth, Transport transport, Refuse refuse)
      : depth_(depth), transport_(transport), refuse_(std::move(refuse)) {}
  ~ImageInput() { unsubscribe(); }

  // (Re)subscribes: after a master restart this registers the subscriber with the new master.
  void subscribe(ros::NodeHandle& nh, const std::string& base_topic, uint32_t queue_size);
  void unsubscribe();
  const std::string& topic() const { return topic_; }  // the resolved base topic (the raw image's name)
  size_t received() const { return received_; }

 private:
  void on_raw(const sensor_msgs::ImageConstPtr& msg);
  void on_compressed(const sensor_msgs::CompressedImageConstPtr& msg);

  bool depth_;
  Transport transport_;
  Refuse refuse_;
  std::string topic_;
  image_transport::Subscriber raw_sub_;
  ros::Subscriber compressed_sub_;
  std::atomic<size_t> received_{0};
};

}  // namespace grasp::rosnode
