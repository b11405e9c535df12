// GraspNode: subscriptions and synchronisation (callback threads), the planning worker (run), publishing,
// diagnostics, and re-registration after a master restart.
#include "rosnode/grasp_node.h"

#include <algorithm>
#include <cstdio>
#include <exception>

#include <cv_bridge/cv_bridge.h>
#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/PoseStamped.h>
#include <image_geometry/pinhole_camera_model.h>
#include <image_transport/camera_common.h>
#include <image_transport/image_transport.h>
#include <opencv2/imgproc.hpp>
#include <sensor_msgs/JointState.h>
#include <std_msgs/String.h>
#include <tf2/exceptions.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <tf2_ros/transform_broadcaster.h>
#include <visualization_msgs/Marker.h>

#include "app/predict_plan.h"
#include "common/check.h"
#include "data/image_io.h"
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

std::string word_of(const std::string& line) { return line.substr(0, line.find(':')); }

Eigen::Isometry3d isometry(const geometry_msgs::Transform& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(t.translation.x, t.translation.y, t.translation.z);
  T.linear() = Eigen::Quaterniond(t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z).normalized().toRotationMatrix();
  return T;
}

geometry_msgs::TransformStamped transform_message(const Eigen::Isometry3d& T, const std_msgs::Header& header,
                                                  const std::string& child) {
  const geometry_msgs::PoseStamped p = pose_message(T, header);
  geometry_msgs::TransformStamped m;
  m.header = header;
  m.child_frame_id = child;
  m.transform.translation.x = p.pose.position.x;
  m.transform.translation.y = p.pose.position.y;
  m.transform.translation.z = p.pose.position.z;
  m.transform.rotation = p.pose.orientation;
  return m;
}

// Intrinsics of the colour stream from its camera_info, through image_geometry; the size is the info's.
robot::Camera camera_from_info(const sensor_msgs::CameraInfo& info, const std::string& topic) {
  image_geometry::PinholeCameraModel model;
  bool ok = false;
  try {
    ok = model.fromCameraInfo(info);
  } catch (const std::exception& e) {
    GRASP_FAIL(topic, ": camera_info cannot be used: ", e.what());
  }
  GRASP_CHECK(ok || model.initialized(), topic, ": camera_info cannot be used");
  robot::Camera c;
  c.name = info.header.frame_id;
  c.width = int(info.width);
  c.height = int(info.height);
  c.fx = model.fx();
  c.fy = model.fy();
  c.cx = model.cx();
  c.cy = model.cy();
  c.source = topic;
  GRASP_CHECK(std::isfinite(c.fx) && std::isfinite(c.fy) && c.fx > 0 && c.fy > 0 && std::isfinite(c.cx) &&
                  std::isfinite(c.cy),
              topic, ": expected positive, finite focal lengths in K, got fx ", c.fx, ", fy ", c.fy);
  GRASP_CHECK(c.width > 0 && c.height > 0, topic, ": expected the image size in camera_info, got ", c.width, " x ",
              c.height);
  return c;
}

}  // namespace

struct GraspNode::Outputs {
  ros::Publisher pose, pregrasp, grasp, status, command, marker, diagnostics;
  image_transport::Publisher image;
  tf2_ros::TransformBroadcaster tf;
  tf2_ros::StaticTransformBroadcaster tf_static;
  std::set<std::string> static_sent;  // camera frames whose YAML transform went out on /tf_static
  std::mutex static_m;
  void shutdown() {
    for (ros::Publisher* p : {&pose, &pregrasp, &grasp, &status, &command, &marker, &diagnostics}) p->shutdown();
    image.shutdown();
  }
};

std::string default_command_topic(const robot::RobotModel& robot) {
  const std::vector<std::string> names = robot.joint_names();
  const std::string first = names.empty() ? "" : names.front();
  const size_t underscore = first.find('_');
  const std::string limb = underscore != std::string::npos && underscore > 0 ? first.substr(0, underscore) : robot.name();
  return "robot/limb/" + limb + "/joint_command";
}

GraspNode::GraspNode(NodeConfig config, ros::NodeHandle nh)
    : cfg_(std::move(config)),
      nh_(nh),
      rgb_in_(false, cfg_.transport, [this](const std::string& t, const std::string& l) { refuse(t, l); }),
      depth_in_(true, cfg_.transport, [this](const std::string& t, const std::string& l) { refuse(t, l); }),
      tf_buffer_(ros::Duration(30)) {
  last_set_at_ = diag_at_ = Clock::now();
  const uint32_t q = uint32_t(cfg_.queue_size);
  if (cfg_.intrinsics == IntrinsicsSource::kCameraInfo) {
    message_filters::sync_policies::ApproximateTime<Image, Image, Info> policy(q);
    policy.setMaxIntervalDuration(ros::Duration(cfg_.slop_s));
    sync3_ = std::make_unique<Sync3>(std::as_const(policy), rgb_in_, depth_in_, info_sub_);
    sync3_->registerCallback(&GraspNode::on_set, this);
  } else {
    message_filters::sync_policies::ApproximateTime<Image, Image> policy(q);
    policy.setMaxIntervalDuration(ros::Duration(cfg_.slop_s));
    sync2_ = std::make_unique<Sync2>(std::as_const(policy), rgb_in_, depth_in_);
    sync2_->registerCallback(&GraspNode::on_pair, this);
  }
  connect();
  if (cfg_.command != CommandTarget::kNone && cfg_.command_repeat_hz > 0)
    command_timer_ = nh_.createSteadyTimer(ros::WallDuration(1.0 / cfg_.command_repeat_hz), &GraspNode::on_command_timer, this);
  diagnostics_timer_ = nh_.createSteadyTimer(ros::WallDuration(1.0 / cfg_.diagnostics_hz), &GraspNode::on_diagnostics_timer, this);
  const std::string mode = cfg_.on_trigger ? "once per call of " + trigger_srv_.getService() + " (std_srvs/Trigger)"
                           : cfg_.rate_hz > 0 ? str_cat("at most ", cfg_.rate_hz, " Hz")
                                              : std::string("every new set (the newest when busy)");
  ROS_INFO_STREAM("ros-node: synchronising " << rgb_in_.topic() << ", " << depth_in_.topic()
                                             << (info_topic_.empty() ? std::string() : ", " + info_topic_)
                                             << " (ApproximateTime, queue " << cfg_.queue_size << ", slop " << cfg_.slop_s
                                             << " s; " << (cfg_.transport == Transport::kRaw ? "raw" : "compressed")
                                             << "), camera pose from "
                                             << (cfg_.camera_pose == CameraPoseSource::kTf ? "tf" : "the camera YAML")
                                             << ", planning " << mode << "; base frame " << cfg_.base_frame);
}

GraspNode::~GraspNode() {
  if (trigger_spinner_) trigger_spinner_->stop();
  diagnostics_timer_.stop();
  command_timer_.stop();
  rgb_in_.unsubscribe();
  depth_in_.unsubscribe();
  info_sub_.unsubscribe();
}

std::shared_ptr<GraspNode::Outputs> GraspNode::outputs() const {
  std::lock_guard<std::mutex> lk(out_m_);
  return out_;
}

void GraspNode::connect() {
  // Old registrations first: roscpp registers a topic with the master only when this process does not
  // already advertise or subscribe it.
  std::shared_ptr<Outputs> old;
  {
    std::lock_guard<std::mutex> lk(out_m_);
    old = std::move(out_);
  }
  if (old) {
    old->shutdown();
    const auto until = Clock::now() + std::chrono::seconds(2);
    while (old.use_count() > 1 && Clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    old.reset();
  }
  const Topics& t = cfg_.topics;
  const uint32_t q = uint32_t(cfg_.queue_size);
  rgb_in_.subscribe(nh_, t.rgb, q);
  depth_in_.subscribe(nh_, t.depth, q);
  if (sync3_) {
    info_topic_ = image_transport::getCameraInfoTopic(rgb_in_.topic());
    info_sub_.subscribe(nh_, info_topic_, q);
  }
  if (cfg_.camera_pose == CameraPoseSource::kTf) {
    tf_listener_.reset();
    tf_listener_ = std::make_unique<tf2_ros::TransformListener>(tf_buffer_, nh_);
  }
  auto out = std::make_shared<Outputs>();
  out->pose = nh_.advertise<geometry_msgs::PoseStamped>(t.pose, 2);
  out->pregrasp = nh_.advertise<sensor_msgs::JointState>(t.pregrasp, 2);
  out->grasp = nh_.advertise<sensor_msgs::JointState>(t.grasp, 2);
  out->status = nh_.advertise<std_msgs::String>(t.status, 10, /*latch=*/true);
  out->marker = nh_.advertise<visualization_msgs::Marker>(t.marker, 2);
  out->diagnostics = nh_.advertise<diagnostic_msgs::DiagnosticArray>("/diagnostics", 10);
  if (cfg_.publish_image) out->image = image_transport::ImageTransport(nh_).advertise(t.image, 2);
  if (cfg_.command != CommandTarget::kNone) {
    out->command = nh_.advertise<baxter_core_msgs::JointCommand>(
        t.command.empty() ? default_command_topic(cfg_.robot) : t.command, 2);
    command_topic_ = out->command.getTopic();
  }
  {
    std::lock_guard<std::mutex> lk(out_m_);
    out_ = out;
  }
  if (cfg_.on_trigger) {
    if (trigger_spinner_) trigger_spinner_->stop();
    trigger_srv_.shutdown();
    ros::NodeHandle trigger_nh(nh_);
    trigger_nh.setCallbackQueue(&trigger_queue_);
    trigger_srv_ = trigger_nh.advertiseService(t.trigger, &GraspNode::on_trigger, this);
    trigger_spinner_ = std::make_unique<ros::AsyncSpinner>(1, &trigger_queue_);
    trigger_spinner_->start();
  }
}

void GraspNode::watch_master() {
  const auto now = Clock::now();
  if (now < next_master_check_) return;
  next_master_check_ = now + std::chrono::seconds(1);
  XmlRpc::XmlRpcValue args, result, payload;
  args[0] = ros::this_node::getName();
  const bool up = ros::master::execute("getPid", args, result, payload, /*wait_for_master=*/false);
  if (!up) {
    if (master_up_) ROS_WARN_STREAM("ros-node: the ROS master at " << ros::master::getURI() << " does not answer");
    master_up_ = false;
    return;
  }
  const int pid = payload.getType() == XmlRpc::XmlRpcValue::TypeInt ? int(payload) : 0;
  const bool restarted = !master_up_ || (master_pid_ != 0 && pid != master_pid_);
  master_up_ = true;
  master_pid_ = pid;
  if (!restarted) return;
  // A master that went away knows nothing of this node: register every subscriber, publisher and service
  // again. Frames from before are not planned (nor commanded) afterwards.
  ROS_WARN_STREAM("ros-node: the ROS master is back (pid " << pid << "): registering again");
  clear_command();
  {
    std::lock_guard<std::mutex> lk(m_);
    latest_.reset();
  }
  connect();
  std::lock_guard<std::mutex> lk(stats_m_);
  ++reconnects_;
}

void GraspNode::refuse(const std::string& topic, const std::string& line) {
  const auto now = Clock::now();
  bool log = false, publish = false;
  {
    std::lock_guard<std::mutex> lk(m_);
    const auto it = refused_.find(line);
    log = it == refused_.end();  // one log line per topic and encoding
    publish = log || now - it->second >= std::chrono::seconds(1);  // the status at most once a second
    if (publish) refused_[line] = now;
  }
  (void)topic;
  count_word(line);
  if (log) ROS_WARN_STREAM(line);
  if (publish) publish_status(line);
}

void GraspNode::on_pair(const sensor_msgs::ImageConstPtr& rgb, const sensor_msgs::ImageConstPtr& depth) {
  on_set(rgb, depth, nullptr);
}

void GraspNode::on_set(const sensor_msgs::ImageConstPtr& rgb, const sensor_msgs::ImageConstPtr& depth,
                       const sensor_msgs::CameraInfoConstPtr& info) {
  const auto now = Clock::now();
  {
    std::lock_guard<std::mutex> lk(m_);
    const bool superseded = latest_ && latest_seq_ != taken_seq_ && !cfg_.on_trigger;
    latest_ = Set{rgb, depth, info, now};
    ++latest_seq_;
    last_set_at_ = now;
    had_set_ = true;
    stale_ = false;
    std::lock_guard<std::mutex> sk(stats_m_);
    ++sets_in_;
    if (superseded) ++sets_dropped_;
  }
  cv_.notify_all();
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
    if (!ros::ok() || stop_) return false;  // shutting down: the call fails
  const auto [ok, line] = answer.get();
  res.success = ok;
  res.message = line;
  return true;
}

void GraspNode::clear_command() {
  std::lock_guard<std::mutex> lk(command_m_);
  command_.reset();
}

void GraspNode::on_command_timer(const ros::SteadyTimerEvent&) {
  std::lock_guard<std::mutex> lk(command_m_);
  const auto out = outputs();
  if (out && command_ && Clock::now() < command_until_) out->command.publish(*command_);
}

void GraspNode::count_word(const std::string& line) {
  std::lock_guard<std::mutex> lk(stats_m_);
  ++words_[word_of(line)];
  last_line_ = line;
}

void GraspNode::publish_status(const std::string& line) {
  std_msgs::String m;
  m.data = line;
  if (const auto out = outputs()) out->status.publish(m);
}

void GraspNode::on_diagnostics_timer(const ros::SteadyTimerEvent&) {
  const auto out = outputs();
  if (!out) return;
  diagnostic_msgs::DiagnosticStatus st;
  st.name = ros::this_node::getName() + ": grasp planning";
  st.hardware_id = cfg_.base_frame;
  const auto kv = [&](const std::string& k, const std::string& v) {
    diagnostic_msgs::KeyValue e;
    e.key = k;
    e.value = v;
    st.values.push_back(e);
  };
  const auto now = Clock::now();
  {
    std::lock_guard<std::mutex> lk(stats_m_);
    const double dt = std::max(1e-6, std::chrono::duration<double>(now - diag_at_).count());
    std::vector<double> v = latency_ms_;
    std::sort(v.begin(), v.end());
    const auto at = [&](double q) { return v.empty() ? 0.0 : v[std::min(v.size() - 1, size_t(q * double(v.size() - 1) + 0.5))]; };
    const std::string word = last_line_.empty() ? "none" : word_of(last_line_);
    st.message = word;
    st.level = word == "ok" || word == "none" ? diagnostic_msgs::DiagnosticStatus::OK
               : word == "error"              ? diagnostic_msgs::DiagnosticStatus::ERROR
                                              : diagnostic_msgs::DiagnosticStatus::WARN;
    kv("sets in per second", str_cat(double(sets_in_ - diag_sets_in_) / dt));
    kv("plans per second", str_cat(double(frames_ - diag_frames_) / dt));
    kv("sets received", str_cat(sets_in_));
    kv("sets dropped (newer ones planned)", str_cat(sets_dropped_));
    kv("frames planned", str_cat(frames_));
    kv("frames ok", str_cat(frames_ok_));
    kv("latency median ms", str_cat(at(0.5)));
    kv("latency p99 ms", str_cat(at(0.99)));
    kv("master reconnects", str_cat(reconnects_));
    for (const auto& [w, n] : words_) kv("status " + w, str_cat(n));
    kv("last status", last_line_);
    diag_sets_in_ = sets_in_;
    diag_frames_ = frames_;
    diag_at_ = now;
  }
  diagnostic_msgs::DiagnosticArray a;
  a.header.stamp = ros::Time::now();
  a.status.push_back(st);
  out->diagnostics.publish(a);
}

std::pair<bool, std::string> GraspNode::process(const Set& set, Clock::time_point taken) {
  const double stamp = set.rgb->header.stamp.toSec();
  const std::string& rgb_topic = rgb_in_.topic();
  const std::string& depth_topic = depth_in_.topic();
  FrameTiming t;
  t.wait_ms = ms_between(set.received, taken);
  std::string line;
  bool ok = false;
  const auto out = outputs();
  try {
    const auto t0 = Clock::now();
    robot::Camera camera = set.info ? camera_from_info(*set.info, info_topic_) : *cfg_.camera;
    // The camera pose at the image's stamp: tf2 (waiting at most the timeout), or the YAML's matrix.
    const std::string& camera_frame = set.rgb->header.frame_id;
    if (cfg_.camera_pose == CameraPoseSource::kTf) {
      GRASP_CHECK(!camera_frame.empty(), rgb_topic, ": expected a header.frame_id (the camera frame for tf)");
      geometry_msgs::TransformStamped T;
      try {
        T = tf_buffer_.lookupTransform(cfg_.base_frame, camera_frame, set.rgb->header.stamp,
                                       ros::Duration(cfg_.tf_timeout_s));
      } catch (const tf2::TransformException& e) {
        throw std::runtime_error(str_cat("no_transform: ", cfg_.base_frame, " <- ", camera_frame, " at stamp ",
                                         stamp_text(stamp), " within ", cfg_.tf_timeout_s, " s: ", e.what()));
      }
      camera.T_base_camera = isometry(T.transform);
    } else if (out && !camera_frame.empty()) {
      std::lock_guard<std::mutex> lk(out->static_m);
      if (out->static_sent.insert(camera_frame).second) {  // the YAML transform for RViz, once per frame
        std_msgs::Header h;
        h.stamp = set.rgb->header.stamp;
        h.frame_id = cfg_.base_frame;
        out->tf_static.sendTransform(transform_message(camera.T_base_camera, h, camera_frame));
      }
    }
    app::Frame frame;
    frame.rgb_name = rgb_topic;
    frame.depth_name = depth_topic;
    frame.rgb = colour_to_rgb(*set.rgb, rgb_topic);
    DepthImage depth = depth_from_message(*set.depth, depth_topic);
    frame.depth_m = data::depth_to_metres(depth.raw, depth_topic);
    frame.plan_depth = depth.raw;
    // The message's encoding says its unit (REP 118); the camera YAML's depth_scale is for files.
    camera.depth_scale = depth.metres_per_unit;
    GRASP_CHECK(frame.rgb.cols == camera.width && frame.rgb.rows == camera.height, rgb_topic, ": expected ",
                camera.width, " x ", camera.height, " images (", camera.source, "), got ", frame.rgb.cols, " x ",
                frame.rgb.rows);
    t.decode_ms = ms_between(t0, Clock::now());
    const cv::Mat rgb_for_image = cfg_.publish_image ? frame.rgb : cv::Mat();

    const app::FramePlanner planner{cfg_.robot, camera, cfg_.plan};
    const app::FrameResult r = app::predict_and_plan(*cfg_.model, std::move(frame), cfg_.frame, &planner);
    t.prepare_ms = r.prepare_ms;
    t.network_ms = r.predict.forward_ms;
    t.plan_ms = r.plan_ms;
    for (const std::string& w : r.warnings) ROS_WARN_STREAM_THROTTLE(10, "ros-node: " << w);

    const auto t1 = Clock::now();
    std::optional<EnvelopeRefusal> refusal;
    const robot::PlannedTarget& commanded = cfg_.command == CommandTarget::kPregrasp ? r.plan.pregrasp : r.plan.grasp;
    if (r.planned && r.plan.ok()) {
      std::lock_guard<std::mutex> lk(command_m_);
      refusal = check_envelope(cfg_.envelope, cfg_.robot, r.plan, commanded,
                               cfg_.command != CommandTarget::kNone ? last_commanded_ : std::nullopt);
    }
    ok = r.planned && r.plan.ok() && !refusal;
    std_msgs::Header header = set.rgb->header;
    header.frame_id = cfg_.base_frame;
    const bool have_grasp = !r.predict.grasps.empty();
    const Grasp chosen = r.planned_rank > 0 ? r.planned_grasp : have_grasp ? r.predict.grasps.front() : Grasp{};
    if (ok && out) {  // joint targets only for an ok plan inside the safety envelope
      out->pose.publish(pose_message(r.plan.target_pose, header));
      out->pregrasp.publish(joint_state_message(r.plan, r.plan.pregrasp, header));
      out->grasp.publish(joint_state_message(r.plan, r.plan.grasp, header));
      out->tf.sendTransform(std::vector<geometry_msgs::TransformStamped>{
          transform_message(r.plan.target_pose, header, "grasp"),
          transform_message(r.plan.pregrasp.pose, header, "pregrasp")});
      if (cfg_.command != CommandTarget::kNone) {
        const baxter_core_msgs::JointCommand cmd = joint_command_message(r.plan, commanded);
        out->command.publish(cmd);
        std::lock_guard<std::mutex> lk(command_m_);
        command_ = cmd;
        last_commanded_ = commanded.ik.q;
        command_until_ = Clock::now() + seconds(cfg_.command_hold_s);
      }
    }
    if (out && r.planned && r.plan.pose_valid && std::isfinite(r.plan.depth_m)) {
      // The chosen rectangle in 3-D: its corners back-projected at the grasp's depth, in the base frame.
      visualization_msgs::Marker mk;
      mk.header = header;
      mk.ns = "grasp";
      mk.id = 0;
      mk.type = visualization_msgs::Marker::LINE_STRIP;
      mk.action = visualization_msgs::Marker::ADD;
      mk.pose.orientation.w = 1;
      mk.scale.x = 0.004;
      mk.color.a = 1;
      (ok ? mk.color.g : mk.color.r) = 1;
      const GraspRect rect = chosen.to_rect();
      for (int k = 0; k <= 4; ++k) {
        const PointRC& p = rect.pts[size_t(k % 4)];
        const Eigen::Vector3d b = camera.to_base(camera.back_project(p.c, p.r, r.plan.depth_m));
        geometry_msgs::Point g;
        g.x = b.x();
        g.y = b.y();
        g.z = b.z();
        mk.points.push_back(g);
      }
      out->marker.publish(mk);
    }
    if (out && cfg_.publish_image && have_grasp && out->image.getNumSubscribers() > 0) {
      cv::Mat shown = rgb_for_image.clone();
      const GraspRect rect = chosen.to_rect();
      const cv::Scalar colour = ok ? cv::Scalar(0, 255, 0) : cv::Scalar(255, 0, 0);  // RGB
      for (int k = 0; k < 4; ++k) {
        const PointRC& a = rect.pts[size_t(k)];
        const PointRC& b = rect.pts[size_t((k + 1) % 4)];
        cv::line(shown, cv::Point2d(a.c, a.r), cv::Point2d(b.c, b.r), colour, k % 2 ? 1 : 3, cv::LINE_AA);
      }
      out->image.publish(cv_bridge::CvImage(set.rgb->header, "rgb8", shown).toImageMsg());
    }
    const auto t2 = Clock::now();
    t.publish_ms = ms_between(t1, t2);
    t.latency_ms = ms_between(set.received, t2);
    line = status_line(r, stamp, t);
    if (refusal) line = refusal->word + ": " + refusal->reason + "; " + line.substr(line.find(": ") + 2);
  } catch (const std::exception& e) {  // a frame that cannot be used: the status says why, the node goes on
    t.latency_ms = ms_between(set.received, Clock::now());
    const std::string what = e.what();
    line = what.rfind("no_transform: ", 0) == 0
               ? str_cat(what, "; latency ", t.latency_ms, " ms")
               : str_cat(dynamic_cast<const grasp::Error*>(&e) ? "bad_frame: " : "error: ", what, "; stamp ",
                         stamp_text(stamp), "; latency ", t.latency_ms, " ms");
  }
  publish_status(line);
  count_word(line);
  if (ok)
    ROS_INFO_STREAM(line);
  else
    ROS_WARN_STREAM(line);
  std::lock_guard<std::mutex> lk(stats_m_);
  ++frames_;
  if (ok) ++frames_ok_;
  if (latency_ms_.size() >= 100000) latency_ms_.erase(latency_ms_.begin(), latency_ms_.begin() + 50000);
  latency_ms_.push_back(t.latency_ms);
  return {ok, line};
}

void GraspNode::run() {
  const auto period = cfg_.rate_hz > 0 ? seconds(1.0 / cfg_.rate_hz) : Clock::duration::zero();
  const auto stale_after = seconds(cfg_.stale_after_s);
  while (ros::ok() && !stop_) {
    watch_master();
    std::optional<Set> job;
    std::shared_ptr<TriggerJob> trigger, expired;
    Clock::time_point now;
    std::string stale_line;
    {
      std::unique_lock<std::mutex> lk(m_);
      cv_.wait_for(lk, std::chrono::milliseconds(20));
      now = Clock::now();
      if (cfg_.on_trigger) {
        if (!triggers_.empty()) {
          const std::shared_ptr<TriggerJob>& front = triggers_.front();
          const bool fresh = latest_ && latest_->received >= front->asked - seconds(cfg_.trigger_max_age_s);
          if (fresh) {
            job = latest_;
            trigger = front;
            triggers_.pop_front();
          } else if (now >= front->asked + seconds(cfg_.trigger_timeout_s)) {
            expired = front;
            triggers_.pop_front();
          }
        }
      } else {
        const bool stalled = cfg_.stale_after_s > 0 && had_set_ && now - last_set_at_ > stale_after;
        if (stalled && !stale_) {
          stale_ = true;
          stale_line = str_cat("stale: no new ", rgb_in_.topic(), " / ", depth_in_.topic(), " set for ",
                               cfg_.stale_after_s, " s (", info_topic_.empty() ? "" : "with camera_info; ",
                               "--stale-after-s); nothing is planned or commanded from older frames");
        }
        if (stalled) {
          taken_seq_ = latest_seq_;  // an old set is never planned
        } else if (latest_ && latest_seq_ != taken_seq_ && now >= next_start_) {
          job = latest_;
          taken_seq_ = latest_seq_;
          next_start_ = now + period;
        }
      }
    }
    if (!stale_line.empty()) {
      clear_command();  // the repeater stops re-sending a target planned on the old frames
      publish_status(stale_line);
      count_word(stale_line);
      ROS_WARN_STREAM(stale_line);
    }
    if (expired) {
      const std::string line = str_cat("no_frame: no ", rgb_in_.topic(), " / ", depth_in_.topic(),
                                       " set (stamps within ", cfg_.slop_s, " s) received from ", cfg_.trigger_max_age_s,
                                       " s before the trigger call to ", cfg_.trigger_timeout_s, " s after it");
      publish_status(line);
      count_word(line);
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
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "%zu frames (%zu ok), %zu sets received, %zu dropped; latency receive -> publish median %.1f ms, "
                "p95 %.1f ms, p99 %.1f ms, max %.1f ms",
                frames_, frames_ok_, sets_in_, sets_dropped_, at(0.5), at(0.95), at(0.99), v.back());
  return buf;
}

}  // namespace grasp::rosnode
