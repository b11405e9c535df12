// The node behind `grasp ros-node`: colour and depth subscribers paired by stamp, one planning worker
// (every new pair, at a rate, or per trigger call), and the publishers of pose, joint targets, status
// and Baxter's JointCommand.
#pragma once
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <baxter_core_msgs/JointCommand.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <std_srvs/Trigger.h>

#include "rosnode/node_config.h"
#include "rosnode/stamp_pairing.h"

namespace grasp::rosnode {

class GraspNode {
 public:
  // Subscribes, advertises and (with on_trigger) offers the service on `nh`.
  GraspNode(NodeConfig config, ros::NodeHandle& nh);
  ~GraspNode();  // stops the trigger thread before the members it uses go
  GraspNode(const GraspNode&) = delete;
  GraspNode& operator=(const GraspNode&) = delete;

  // The planning loop: returns once ros::ok() is false (pending trigger calls are answered false).
  void run();

  // "N frames (K ok); latency median M ms, p95 P ms, max X ms" over the frames processed so far.
  std::string summary() const;

 private:
  using Clock = std::chrono::steady_clock;
  struct Arrival {
    sensor_msgs::ImageConstPtr msg;
    Clock::time_point received;
  };
  using Pairer = StampPairer<Arrival, Arrival>;
  using Pair = Pairer::Pair;
  struct TriggerJob {
    Clock::time_point asked;
    std::promise<std::pair<bool, std::string>> done;
  };

  void on_colour(const sensor_msgs::ImageConstPtr& msg);
  void on_depth(const sensor_msgs::ImageConstPtr& msg);
  void take_pair(std::optional<Pair> pair);  // under m_
  void refuse(const std::string& topic, const std::string& encoding, bool depth);
  bool on_trigger(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  void on_command_timer(const ros::SteadyTimerEvent& event);
  // Decodes, predicts, plans and publishes one pair; returns (plan ok, status line).
  std::pair<bool, std::string> process(const Pair& pair, Clock::time_point taken);
  void publish_status(const std::string& line);

  NodeConfig cfg_;
  ros::Subscriber rgb_sub_, depth_sub_;
  ros::Publisher pose_pub_, pregrasp_pub_, grasp_pub_, status_pub_, command_pub_;
  // The trigger service on its own queue and thread: a call waiting for its plan never holds up the
  // image callbacks (the global queue's threads), and calls are answered one after another.
  ros::CallbackQueue trigger_queue_;
  std::unique_ptr<ros::AsyncSpinner> trigger_spinner_;
  ros::ServiceServer trigger_srv_;
  ros::SteadyTimer command_timer_;
  std::string rgb_topic_, depth_topic_, command_topic_;  // resolved names

  std::mutex m_;  // guards the members below up to stats_
  std::condition_variable cv_;
  Pairer pairer_;
  std::optional<Pair> latest_;
  uint64_t latest_seq_ = 0, taken_seq_ = 0;
  Clock::time_point next_start_{}, last_pair_at_{};
  std::deque<std::shared_ptr<TriggerJob>> triggers_;
  std::map<std::string, Clock::time_point> refused_;  // topic + encoding → last status published

  std::mutex command_m_;
  std::optional<baxter_core_msgs::JointCommand> command_;
  Clock::time_point command_until_{};

  mutable std::mutex stats_m_;
  size_t frames_ = 0, frames_ok_ = 0;
  std::vector<double> latency_ms_;
};

}  // namespace grasp::rosnode
