// GraspNode: subscriptions and pairing (callback threads), the planning worker (run), publishing.
#include "rosnode/grasp_node.h"

#include <algorithm>
#include <cstdio>
#include <exception>

#include <geometry_msgs/PoseStamped.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/String.h>

#include "common/check.h"
#include "data/image_io.h"
#include "app/predict_plan.h"
#include "rosnode/image_convert.h"
#include "rosnode/messages.h"

namespace grasp::rosnode {
namespace {

double ms_between(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

std::chrono::steady_clock::duration seconds(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(s));
}

}  // namespace

std::string default_command_topic(const robot::RobotModel& robot) {
  const std::vector<std::string> names = robot.joint_names();
  const std::string first = names.empty() ? "" : names.front();
  const size_t underscore = first.find('_');
  const std::string limb = underscore != std::string::npos && underscore > 0 ? first.substr(0, underscore) : robot.name();
  return "robot/limb/" + limb + "/joint_command";
}

GraspNode::GraspNode(NodeConfig config, ros::NodeHandle& nh) : cfg_(std::move(config)), pairer_(cfg_.slop_s) {
  last_pair_at_ = Clock::now();  // "no pair yet" is worth a warning only some seconds after the start
  const Topics& t = cfg_.topics;
  // Latency first: no Nagle delay on the image connections.
  const ros::TransportHints hints = ros::TransportHints().tcpNoDelay();
  rgb_sub_ = nh.subscribe(t.rgb, 2, &GraspNode::on_colour, this, hints);
  depth_sub_ = nh.subscribe(t.depth, 2, &GraspNode::on_depth, this, hints);
  rgb_topic_ = rgb_sub_.getTopic();
  depth_topic_ = depth_sub_.getTopic();
  pose_pub_ = nh.advertise<geometry_msgs::PoseStamped>(t.pose, 2);
  pregrasp_pub_ = nh.advertise<sensor_msgs::JointState>(t.pregrasp, 2);
  grasp_pub_ = nh.advertise<sensor_msgs::JointState>(t.grasp, 2);
  status_pub_ = nh.advertise<std_msgs::String>(t.status, 10, /*latch=*/true);
  if (cfg_.command != CommandTarget::kNone) {
    command_pub_ = nh.advertise<baxter_core_msgs::JointCommand>(
        t.command.empty() ? default_command_topic(cfg_.robot) : t.command, 2);
    command_topic_ = command_pub_.getTopic();
    if (cfg_.command_repeat_hz > 0)
      command_timer_ = nh.createSteadyTimer(ros::WallDuration(1.0 / cfg_.command_repeat_hz), &GraspNode::on_command_timer, this);
  }
  if (cfg_.on_trigger) {
    ros::NodeHandle trigger_nh(nh);
    trigger_nh.setCallbackQueue(&trigger_queue_);
    trigger_srv_ = trigger_nh.advertiseService(t.trigger, &GraspNode::on_trigger, this);
    trigger_spinner_ = std::make_unique<ros::AsyncSpinner>(1, &trigger_queue_);
    trigger_spinner_->start();
  }
  const std::string mode = cfg_.on_trigger ? "once per call of " + trigger_srv_.getService() + " (std_srvs/Trigger)"
                           : cfg_.rate_hz > 0 ? str_cat("at most ", cfg_.rate_hz, " Hz")
                                              : std::string("every new pair (the newest when busy)");
  ROS_INFO_STREAM("ros-node: pairing " << rgb_topic_ << " and " << depth_topic_ << " (stamps within " << cfg_.slop_s
                                       << " s), planning " << mode << "; publishing " << pose_pub_.getTopic() << ", "
                                       << pregrasp_pub_.getTopic() << ", " << grasp_pub_.getTopic() << ", "
                                       << status_pub_.getTopic()
                                       << (command_topic_.empty() ? std::string() : ", " + command_topic_));
}

GraspNode::~GraspNode() {
  if (trigger_spinner_) trigger_spinner_->stop();
}

void GraspNode::refuse(const std::string& topic, const std::string& encoding, bool depth) {
  const std::string line = unsupported_encoding_line(topic, encoding, depth);
  const auto now = Clock::now();
  bool log = false, publish = false;
  {
    std::lock_guard<std::mutex> lk(m_);
    const std::string key = topic + '\n' + encoding;
    const auto it = refused_.find(key);
    log = it == refused_.end();  // one log line per topic and encoding
    publish = log || now - it->second >= std::chrono::seconds(1);  // the status at most once a second
    if (publish) refused_[key] = now;
  }
  if (log) ROS_WARN_STREAM(line);
  if (publish) publish_status(line);
}

void GraspNode::take_pair(std::optional<Pair> pair) {
  const auto now = Clock::now();
  if (pair) {
    latest_ = std::move(*pair);
    ++latest_seq_;
    last_pair_at_ = now;
    cv_.notify_all();
  } else if (pairer_.buffered_a() > 0 && pairer_.buffered_b() > 0 && now - last_pair_at_ > std::chrono::seconds(5)) {
    ROS_WARN_STREAM_THROTTLE(5, "ros-node: colour and depth messages arrive but no two stamps lie within --slop-s "
                                    << cfg_.slop_s << " s; no frame is planned");
  }
}

void GraspNode::on_colour(const sensor_msgs::ImageConstPtr& msg) {
  const auto received = Clock::now();
  if (!colour_encoding_supported(msg->encoding)) return refuse(rgb_topic_, msg->encoding, false);
  std::lock_guard<std::mutex> lk(m_);
  take_pair(pairer_.add_a(stamp_seconds(*msg), Arrival{msg, received}));
}

void GraspNode::on_depth(const sensor_msgs::ImageConstPtr& msg) {
  const auto received = Clock::now();
  if (!depth_encoding_supported(msg->encoding)) return refuse(depth_topic_, msg->encoding, true);
  std::lock_guard<std::mutex> lk(m_);
  take_pair(pairer_.add_b(stamp_seconds(*msg), Arrival{msg, received}));
}

bool GraspNode::on_trigger(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  auto job = std::make_shared<TriggerJob>();
  job->asked = Clock::now();
  std::future<std::pair<bool, std::string>> answer = job->done.get_future();
  {
    std::lock_guard<std::mutex> lk(m_);
    triggers_.push_back(job);
  }
  cv_.notify_all();
  while (answer.wait_for(std::chrono::milliseconds(100)) != std::future_status::ready)
    if (!ros::ok()) return false;  // shutting down: the call fails
  const auto [ok, line] = answer.get();
  res.success = ok;
  res.message = line;
  return true;
}

void GraspNode::on_command_timer(const ros::SteadyTimerEvent&) {
  std::lock_guard<std::mutex> lk(command_m_);
  if (command_ && Clock::now() < command_until_) command_pub_.publish(*command_);
}

void GraspNode::publish_status(const std::string& line) {
  std_msgs::String m;
  m.data = line;
  status_pub_.publish(m);
}

std::pair<bool, std::string> GraspNode::process(const Pair& pair, Clock::time_point taken) {
  const Clock::time_point received = std::max(pair.a.received, pair.b.received);
  const double stamp = pair.stamp_a;
  FrameTiming t;
  t.wait_ms = ms_between(received, taken);
  std::string line;
  bool ok = false;
  try {
    const auto t0 = Clock::now();
    app::Frame frame;
    frame.rgb_name = rgb_topic_;
    frame.depth_name = depth_topic_;
    frame.rgb = colour_to_rgb(*pair.a.msg, rgb_topic_);
    DepthImage depth = depth_from_message(*pair.b.msg, depth_topic_);
    frame.depth_m = data::depth_to_metres(depth.raw, depth_topic_);
    frame.plan_depth = depth.raw;
    // The message's encoding says its unit (REP 118); the camera YAML's depth_scale is for files.
    robot::Camera camera = cfg_.camera;
    camera.depth_scale = depth.metres_per_unit;
    GRASP_CHECK(frame.rgb.cols == camera.width && frame.rgb.rows == camera.height, rgb_topic_, ": expected ",
                camera.width, " x ", camera.height, " images (", camera.source, "), got ", frame.rgb.cols, " x ",
                frame.rgb.rows);
    t.decode_ms = ms_between(t0, Clock::now());

    const app::FramePlanner planner{cfg_.robot, camera, cfg_.plan};
    const app::FrameResult r = app::predict_and_plan(*cfg_.model, std::move(frame), cfg_.frame, &planner);
    t.prepare_ms = r.prepare_ms;
    t.network_ms = r.predict.forward_ms;
    t.plan_ms = r.plan_ms;
    for (const std::string& w : r.warnings) ROS_WARN_STREAM_THROTTLE(10, "ros-node: " << w);

    const auto t1 = Clock::now();
    ok = r.planned && r.plan.ok();
    if (ok) {  // joint targets only for a plan whose both targets are reachable and whose opening fits
      std_msgs::Header header = pair.a.msg->header;
      header.frame_id = cfg_.robot.base_frame();
      pose_pub_.publish(pose_message(r.plan.target_pose, header));
      pregrasp_pub_.publish(joint_state_message(r.plan, r.plan.pregrasp, header));
      grasp_pub_.publish(joint_state_message(r.plan, r.plan.grasp, header));
      if (cfg_.command != CommandTarget::kNone) {
        const auto& target = cfg_.command == CommandTarget::kPregrasp ? r.plan.pregrasp : r.plan.grasp;
        const baxter_core_msgs::JointCommand cmd = joint_command_message(r.plan, target);
        command_pub_.publish(cmd);
        std::lock_guard<std::mutex> lk(command_m_);
        command_ = cmd;
        command_until_ = Clock::now() + seconds(cfg_.command_hold_s);
      }
    }
    const auto t2 = Clock::now();
    t.publish_ms = ms_between(t1, t2);
    t.latency_ms = ms_between(received, t2);
    line = status_line(r, stamp, t);
  } catch (const std::exception& e) {  // a frame that cannot be used: the status says why, the node goes on
    t.latency_ms = ms_between(received, Clock::now());
    line = str_cat(dynamic_cast<const grasp::Error*>(&e) ? "bad_frame: " : "error: ", e.what(), "; stamp ",
                   stamp_text(stamp), "; latency ", t.latency_ms, " ms");
  }
  publish_status(line);
  if (ok)
    ROS_INFO_STREAM(line);
  else
    ROS_WARN_STREAM(line);
  std::lock_guard<std::mutex> lk(stats_m_);
  ++frames_;
  if (ok) ++frames_ok_;
  latency_ms_.push_back(t.latency_ms);
  return {ok, line};
}

void GraspNode::run() {
  const auto period = cfg_.rate_hz > 0 ? seconds(1.0 / cfg_.rate_hz) : Clock::duration::zero();
  while (ros::ok()) {
    std::optional<Pair> job;
    std::shared_ptr<TriggerJob> trigger, expired;
    Clock::time_point now;
    {
      std::unique_lock<std::mutex> lk(m_);
      cv_.wait_for(lk, std::chrono::milliseconds(20));
      now = Clock::now();
      if (cfg_.on_trigger) {
        if (!triggers_.empty()) {
          const std::shared_ptr<TriggerJob>& front = triggers_.front();
          const bool fresh = latest_ && std::max(latest_->a.received, latest_->b.received) >=
                                            front->asked - seconds(cfg_.trigger_max_age_s);
          if (fresh) {
            job = latest_;
            trigger = front;
            triggers_.pop_front();
          } else if (now >= front->asked + seconds(cfg_.trigger_timeout_s)) {
            expired = front;
            triggers_.pop_front();
          }
        }
      } else if (latest_ && latest_seq_ != taken_seq_ && now >= next_start_) {
        job = latest_;
        taken_seq_ = latest_seq_;
        next_start_ = now + period;
      }
    }
    if (expired) {
      const std::string line = str_cat("no_frame: no ", rgb_topic_, " / ", depth_topic_, " pair (stamps within ",
                                       cfg_.slop_s, " s) received from ", cfg_.trigger_max_age_s,
                                       " s before the trigger call to ", cfg_.trigger_timeout_s, " s after it");
      publish_status(line);
      ROS_WARN_STREAM(line);
      expired->done.set_value({false, line});
    }
    if (job) {
      auto answer = process(*job, now);
      if (trigger) trigger->done.set_value(std::move(answer));
    }
  }
  std::lock_guard<std::mutex> lk(m_);
  for (auto& pending : triggers_) pending->done.set_value({false, "shutting down"});
  triggers_.clear();
}

std::string GraspNode::summary() const {
  std::lock_guard<std::mutex> lk(stats_m_);
  std::vector<double> v = latency_ms_;
  if (v.empty()) return str_cat(frames_, " frames planned");
  std::sort(v.begin(), v.end());
  const auto at = [&](double q) { return v[std::min(v.size() - 1, size_t(q * double(v.size() - 1) + 0.5))]; };
  char buf[256];
  std::snprintf(buf, sizeof buf, "%zu frames (%zu ok); latency receive -> publish median %.1f ms, p95 %.1f ms, max %.1f ms",
                frames_, frames_ok_, at(0.5), at(0.95), v.back());
  return buf;
}

}  // namespace grasp::rosnode
