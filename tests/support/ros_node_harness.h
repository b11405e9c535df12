// Test and benchmark helper (ROS builds only): `grasp ros-node` as a child process of a RosSession,
// inboxes for the topics it publishes, and image messages made from OpenCV images.
#pragma once
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>

#include "support/child_process.h"
#include "support/cli_run.h"
#include "support/ros_session.h"

namespace grasp::testing {

using SteadyClock = std::chrono::steady_clock;

// Polls `done` every 10 ms until it is true (true) or timeout_s passes (false).
inline bool wait_until(const std::function<bool()>& done, double timeout_s) {
  const auto deadline = SteadyClock::now() + std::chrono::duration<double>(timeout_s);
  while (!done()) {
    if (SteadyClock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

// Every message of type M that arrives on one topic, with its arrival time.
template <class M>
class Inbox {
 public:
  Inbox(ros::NodeHandle& nh, const std::string& topic) { sub_ = nh.subscribe(topic, 50, &Inbox<M>::on, this); }
  ~Inbox() { sub_.shutdown(); }
  Inbox(const Inbox&) = delete;
  Inbox& operator=(const Inbox&) = delete;

  size_t count() {
    std::lock_guard<std::mutex> lk(m_);
    return msgs_.size();
  }
  std::vector<M> messages() {
    std::lock_guard<std::mutex> lk(m_);
    return msgs_;
  }
  SteadyClock::time_point arrival(size_t i) {
    std::lock_guard<std::mutex> lk(m_);
    return times_.at(i);
  }
  // Waits until at least n messages have arrived; false after timeout_s.
  bool wait_for(size_t n, double timeout_s) {
    std::unique_lock<std::mutex> lk(m_);
    return cv_.wait_for(lk, std::chrono::duration<double>(timeout_s), [&] { return msgs_.size() >= n; });
  }
  size_t publishers() const { return sub_.getNumPublishers(); }
  std::string topic() const { return sub_.getTopic(); }

 private:
  void on(const boost::shared_ptr<M const>& m) {
    std::lock_guard<std::mutex> lk(m_);
    msgs_.push_back(*m);
    times_.push_back(SteadyClock::now());
    cv_.notify_all();
  }

  ros::Subscriber sub_;
  std::mutex m_;
  std::condition_variable cv_;
  std::vector<M> msgs_;
  std::vector<SteadyClock::time_point> times_;
};

// An image message of `img` (continuous or not) with `encoding`, little-endian, unpadded rows.
inline sensor_msgs::Image image_message(const cv::Mat& img, const std::string& encoding, ros::Time stamp,
                                        const std::string& frame_id = "camera_color_optical_frame") {
  sensor_msgs::Image m;
  m.header.stamp = stamp;
  m.header.frame_id = frame_id;
  m.height = img.rows;
  m.width = img.cols;
  m.encoding = encoding;
  m.is_bigendian = 0;
  m.step = static_cast<uint32_t>(img.cols * img.elemSize());
  m.data.resize(size_t(m.step) * img.rows);
  for (int r = 0; r < img.rows; ++r) std::memcpy(m.data.data() + size_t(r) * m.step, img.ptr(r), m.step);
  return m;
}

// `grasp ros-node ARGS __ns:=/NS` started against the session's master; output in DIR/node.out, node.err.
class NodeProcess {
 public:
  NodeProcess(const RosSession& session, const std::filesystem::path& dir, const std::string& ns,
              std::vector<std::string> args)
      : out_(dir / "node.out"), err_(dir / "node.err") {
    std::vector<std::string> argv{GRASP_BINARY, "ros-node"};
    argv.insert(argv.end(), args.begin(), args.end());
    argv.push_back("__ns:=/" + ns);
    proc_ = std::make_unique<ChildProcess>(argv, session.node_env(), out_, err_);
  }
  // Another way of starting the node (roslaunch, the nodelet tool): `argv` as it is, `env` added to the
  // session's; output in DIR/node.out, node.err.
  NodeProcess(const RosSession& session, const std::filesystem::path& dir, const std::vector<std::string>& argv,
              const std::map<std::string, std::string>& env)
      : out_(dir / "node.out"), err_(dir / "node.err") {
    std::map<std::string, std::string> e = session.node_env();
    for (const auto& [k, v] : env) e[k] = v;
    proc_ = std::make_unique<ChildProcess>(argv, e, out_, err_);
  }
  pid_t pid() const { return proc_->pid(); }
  bool running() { return proc_->running(); }
  int stop(double timeout_s = 20) { return proc_->stop(SIGINT, timeout_s); }
  bool stop_timed_out() const { return proc_->timed_out(); }
  std::string log() const { return slurp(out_) + slurp(err_); }
  // True once the log holds `needle` (polled: the node writes it after publishing what the test saw).
  bool wait_for_log(const std::string& needle, double timeout_s) const {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (log().find(needle) == std::string::npos) {
      if (std::chrono::steady_clock::now() >= until) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return true;
  }

 private:
  std::filesystem::path out_, err_;
  std::unique_ptr<ChildProcess> proc_;
};

}  // namespace grasp::testing
