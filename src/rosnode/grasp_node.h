// The node behind `grasp ros-node` and the nodelet: colour, depth (and camera_info) synchronised by
// message_filters (ApproximateTime), the camera pose from tf2, one planning worker (every new set, at
// a rate, or per trigger call) that publishes pose, joint targets, tf frames, marker, annotated image,
// status, diagnostics and Baxter's JointCommand inside the safety envelope; it re-registers everything
// when the ROS master restarts.
#pragma once
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <baxter_core_msgs/JointCommand.h>
#include <message_filters/subscriber.h>
#include <message_filters/sync_policies/approximate_time.h>
#include <message_filters/synchronizer.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include "rosnode/image_input.h"
#include "rosnode/node_config.h"

namespace grasp::rosnode {

class GraspNode {
 public:
  // Subscribes, advertises and (with on_trigger) offers the service: topics on `nh`.
  GraspNode(NodeConfig config, ros::NodeHandle nh);
  ~GraspNode();  // stops the trigger thread before the members it uses go
  GraspNode(const GraspNode&) = delete;
  GraspNode& operator=(const GraspNode&) = delete;

  // The planning loop: returns once ros::ok() is false or stop() was called (pending trigger calls
  // are answered false).
  void run();
  void stop() { stop_ = true; }

  // "N frames (K ok); latency median M ms, p95 P ms, max X ms" over the frames processed so far.
  std::string summary() const;

 private:
  using Clock = std::chrono::steady_clock;
  using Image = sensor_msgs::Image;
  using Info = sensor_msgs::CameraInfo;
  using Sync2 = message_filters::Synchronizer<message_filters::sync_policies::ApproximateTime<Image, Image>>;
  using Sync3 = message_filters::Synchronizer<message_filters::sync_policies::ApproximateTime<Image, Image, Info>>;
  struct Set {
    sensor_msgs::ImageConstPtr rgb, depth;
    sensor_msgs::CameraInfoConstPtr info;  // with intrinsics from camera_info
    Clock::time_point received;
  };
  struct TriggerJob {
    Clock::time_point asked;
    std::promise<std::pair<bool, std::string>> done;
  };
  struct Outputs;  // the publishers, replaced as a whole when the master restarts

  void connect();  // subscribes and advertises with the master of the moment
  void watch_master();
  std::shared_ptr<Outputs> outputs() const;
  void on_pair(const sensor_msgs::ImageConstPtr& rgb, const sensor_msgs::ImageConstPtr& depth);
  void on_set(const sensor_msgs::ImageConstPtr& rgb, const sensor_msgs::ImageConstPtr& depth,
              const sensor_msgs::CameraInfoConstPtr& info);
  void refuse(const std::string& topic, const std::string& line);
  bool on_trigger(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  void on_command_timer(const ros::SteadyTimerEvent& event);
  void on_diagnostics_timer(const ros::SteadyTimerEvent& event);
  // Decodes, predicts, plans and publishes one set; returns (plan ok and published, status line).
  std::pair<bool, std::string> process(const Set& set, Clock::time_point taken);
  void publish_status(const std::string& line);
  void count_word(const std::string& line);
  void clear_command();

  NodeConfig cfg_;
  ros::NodeHandle nh_;
  std::atomic<bool> stop_{false};
  ImageInput rgb_in_, depth_in_;
  message_filters::Subscriber<Info> info_sub_;
  std::unique_ptr<Sync2> sync2_;
  std::unique_ptr<Sync3> sync3_;
  tf2_ros::Buffer tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  mutable std::mutex out_m_;
  std::shared_ptr<Outputs> out_;
  // The trigger service on its own queue and thread: a call waiting for its plan never holds up the
  // image callbacks (the global queue's threads), and calls are answered one after another.
  ros::CallbackQueue trigger_queue_;
  std::unique_ptr<ros::AsyncSpinner> trigger_spinner_;
  ros::ServiceServer trigger_srv_;
  ros::SteadyTimer command_timer_, diagnostics_timer_;
  std::string info_topic_, command_topic_;  // resolved names
  int master_pid_ = 0;
  bool master_up_ = true;
  Clock::time_point next_master_check_{};

  std::mutex m_;  // guards the members below up to command_m_
  std::condition_variable cv_;
  std::optional<Set> latest_;
  uint64_t latest_seq_ = 0, taken_seq_ = 0;
  Clock::time_point next_start_{}, last_set_at_{};
  bool had_set_ = false, stale_ = false;
  std::deque<std::shared_ptr<TriggerJob>> triggers_;
  std::map<std::string, Clock::time_point> refused_;  // refusal line → last status published

  std::mutex command_m_;
  std::optional<baxter_core_msgs::JointCommand> command_;
  std::optional<robot::JointVector> last_commanded_;
  Clock::time_point command_until_{};

  mutable std::mutex stats_m_;
  size_t frames_ = 0, frames_ok_ = 0, sets_in_ = 0, sets_dropped_ = 0, reconnects_ = 0;
  std::vector<double> latency_ms_;            // every processed frame (bounded, the newest kept)
  std::map<std::string, size_t> words_;       // status word → count
  std::string last_line_;
  size_t diag_sets_in_ = 0, diag_frames_ = 0;  // at the last diagnostics message
  Clock::time_point diag_at_{};
};

}  // namespace grasp::rosnode
