// Helpers of the tests/rosnode tests against a real master: the reference plan (`grasp predict` then
// `grasp plan` on the same files), the Cornell images as messages' pixels, the node's inputs and
// outputs as topics, tf and camera_info as a driver sends them, the comparisons.
#pragma once
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>

#include <baxter_core_msgs/JointCommand.h>
#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/PoseStamped.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/String.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <visualization_msgs/Marker.h>

#include "robot/camera.h"
#include "robot/pose_math.h"
#include "robot/robot_model.h"
#include "support/cli_run.h"
#include "support/ros_node_harness.h"
#include "support/ros_session.h"
#include "support/scratch.h"
#include "support/shared.h"

namespace grasp::testing::rosnode {

namespace fs = std::filesystem;
using json = nlohmann::json;

inline fs::path repo(const std::string& rel) { return fs::path(GRASP_SOURCE_DIR) / rel; }

inline std::string seventeen(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// What `grasp predict` finds on the files and `grasp plan` makes of its best grasp: the reference.
struct Reference {
  json grasp;  // predict's grasps[0]
  json plan;   // plan's JSON
};
inline Reference reference_plan(const Scratch& s, const fs::path& weights, const fs::path& rgb, const fs::path& depth,
                         const fs::path& camera, const std::string& tag) {
  Reference ref;
  const fs::path pj = s.dir / (tag + "_predict.json"), plj = s.dir / (tag + "_plan.json");
  const CliRun p = run_grasp(s, "predict --checkpoint " + weights.string() + " --rgb " + rgb.string() + " --depth " +
                                    depth.string() + " --crop center --json " + pj.string());
  EXPECT_EQ(p.code, 0) << p.err;
  const json pr = json::parse(slurp(pj));
  EXPECT_FALSE(pr["grasps"].empty()) << pr.dump();
  if (pr["grasps"].empty()) return ref;
  ref.grasp = pr["grasps"][0];
  const std::string g = seventeen(ref.grasp["center_xy"][0]) + "," + seventeen(ref.grasp["center_xy"][1]) + "," +
                        seventeen(ref.grasp["angle_deg"]) + "," + seventeen(ref.grasp["opening_px"]);
  const CliRun pl = run_grasp(s, "plan --robot " + repo("configs/robots/baxter_left.yaml").string() + " --camera " +
                                     camera.string() + " --grasp " + g + " --depth " + depth.string() + " --json " +
                                     plj.string());
  EXPECT_TRUE(pl.code == 0 || pl.code == 3) << pl.err;  // 3: a plan that fails (unreachable, opening)
  ref.plan = json::parse(slurp(plj));
  return ref;
}

inline const grasp::robot::RobotModel& baxter() {
  static const grasp::robot::RobotModel m = grasp::robot::RobotModel::load(repo("configs/robots/baxter_left.yaml").string());
  return m;
}

inline RosSession& session() {
  try {
    return RosSession::start("grasp_ros_node_test");
  } catch (const std::exception& e) {
    ADD_FAILURE() << e.what();
    throw;
  }
}

// The colour image as rgb8 pixels (OpenCV reads BGR).
inline cv::Mat read_rgb(const fs::path& file) {
  cv::Mat bgr = cv::imread(file.string(), cv::IMREAD_COLOR), rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

inline void expect_joint_target(const sensor_msgs::JointState& js, const json& target, const ros::Time& stamp,
                         const std::string& what, double tol = 1e-9) {
  ASSERT_TRUE(target["reachable"].get<bool>()) << what;
  EXPECT_EQ(js.header.stamp, stamp) << what;
  ASSERT_EQ(js.name, baxter().joint_names()) << what;
  ASSERT_EQ(js.position.size(), js.name.size()) << what;
  for (size_t i = 0; i < js.name.size(); ++i)
    EXPECT_NEAR(js.position[i], target["joints"][js.name[i]].get<double>(), tol) << what << " " << js.name[i];
}

inline void expect_pose(const geometry_msgs::PoseStamped& p, const json& plan, const ros::Time& stamp) {
  EXPECT_EQ(p.header.stamp, stamp);
  EXPECT_EQ(p.header.frame_id, plan["base_frame"].get<std::string>());
  const json& pos = plan["target_pose"]["position"];
  const json& q = plan["target_pose"]["quaternion_xyzw"];
  EXPECT_NEAR(p.pose.position.x, pos[0].get<double>(), 1e-9);
  EXPECT_NEAR(p.pose.position.y, pos[1].get<double>(), 1e-9);
  EXPECT_NEAR(p.pose.position.z, pos[2].get<double>(), 1e-9);
  EXPECT_NEAR(p.pose.orientation.x, q[0].get<double>(), 1e-9);
  EXPECT_NEAR(p.pose.orientation.y, q[1].get<double>(), 1e-9);
  EXPECT_NEAR(p.pose.orientation.z, q[2].get<double>(), 1e-9);
  EXPECT_NEAR(p.pose.orientation.w, q[3].get<double>(), 1e-9);
}

// The node in its world: the inputs it subscribes, the outputs it publishes, tf, camera_info.

// Bounds of every wait (a loaded 2-core machine: the network's forward pass alone can take seconds).
inline constexpr double kNodeStartS = 120;  // model load + registration + connections
inline constexpr double kFrameS = 60;       // one frame: receive -> publish, and the transport around it
inline constexpr double kQuietS = 1.5;      // how long "nothing else arrives" is watched

// The Cornell image whose best grasp (authors' GI-NNet) the Baxter can execute: of the 75 shared images
// only this one's best grasp opens narrowly enough (28 px at about 1 m, inside the gripper's 0.016 to
// 0.058 m) to plan `ok` with the nominal camera pose; the tests check that against `grasp plan` itself.
// The node's mechanics are tested on one centre crop (--crop center: one window, the plan known);
// the framing itself is tested in tests/eval/framing_test.cpp.
inline constexpr const char* kOkSample = "pcd0153";
inline constexpr const char* kMetresCamera = "configs/cameras/realsense_d435_640x480_metres.yaml";

// One static broadcaster for the process (a second would latch only its own transforms on /tf_static).
inline tf2_ros::StaticTransformBroadcaster& static_tf() {
  static tf2_ros::StaticTransformBroadcaster b;
  return b;
}

// T as the transform message from `parent` to `child` at `stamp`.
inline geometry_msgs::TransformStamped transform_stamped(const Eigen::Isometry3d& T, const std::string& parent,
                                                         const std::string& child, const ros::Time& stamp) {
  geometry_msgs::TransformStamped m;
  m.header.stamp = stamp;
  m.header.frame_id = parent;
  m.child_frame_id = child;
  m.transform.translation.x = T.translation().x();
  m.transform.translation.y = T.translation().y();
  m.transform.translation.z = T.translation().z();
  const auto q = grasp::robot::quaternion_xyzw(T.linear());
  m.transform.rotation.x = q[0];
  m.transform.rotation.y = q[1];
  m.transform.rotation.z = q[2];
  m.transform.rotation.w = q[3];
  return m;
}

inline void send_static(const Eigen::Isometry3d& T_base_camera, const std::string& child) {
  static_tf().sendTransform(transform_stamped(T_base_camera, baxter().base_frame(), child, ros::Time::now()));
}

// The camera YAML's intrinsics as the driver would publish them (no distortion).
inline sensor_msgs::CameraInfo camera_info(const grasp::robot::Camera& c, const ros::Time& stamp, const std::string& frame) {
  sensor_msgs::CameraInfo m;
  m.header.stamp = stamp;
  m.header.frame_id = frame;
  m.width = uint32_t(c.width);
  m.height = uint32_t(c.height);
  m.distortion_model = "plumb_bob";
  m.D = {0, 0, 0, 0, 0};
  m.K = {c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1};
  m.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  m.P = {c.fx, 0, c.cx, 0, 0, c.fy, c.cy, 0, 0, 0, 1, 0};
  return m;
}

// Everything the node publishes under /NS, and /diagnostics.
struct Outs {
  Outs(ros::NodeHandle& nh, const std::string& ns)
      : status(nh, "/" + ns + "/grasp/status"),
        grasp(nh, "/" + ns + "/grasp/joint_target/grasp"),
        pregrasp(nh, "/" + ns + "/grasp/joint_target/pregrasp"),
        pose(nh, "/" + ns + "/grasp/pose"),
        command(nh, "/" + ns + "/robot/limb/left/joint_command"),
        marker(nh, "/" + ns + "/grasp/marker"),
        image(nh, "/" + ns + "/grasp/image"),
        diagnostics(nh, "/diagnostics") {}
  bool connected(bool with_command) {
    return status.publishers() && grasp.publishers() && marker.publishers() && image.publishers() &&
           (!with_command || command.publishers());
  }
  std::string last_status() {
    const auto m = status.messages();
    return m.empty() ? "" : m.back().data;
  }
  Inbox<std_msgs::String> status;
  Inbox<sensor_msgs::JointState> grasp, pregrasp;
  Inbox<geometry_msgs::PoseStamped> pose;
  Inbox<baxter_core_msgs::JointCommand> command;
  Inbox<visualization_msgs::Marker> marker;
  Inbox<sensor_msgs::Image> image;
  Inbox<diagnostic_msgs::DiagnosticArray> diagnostics;
};

// The RealSense driver's topics under /NS/CAMERA (colour, aligned depth, colour camera_info).
struct Ins {
  Ins(ros::NodeHandle& nh, const std::string& ns, bool with_info, const std::string& camera = "camera")
      : rgb(nh.advertise<sensor_msgs::Image>("/" + ns + "/" + camera + "/color/image_raw", 4)),
        depth(nh.advertise<sensor_msgs::Image>("/" + ns + "/" + camera + "/aligned_depth_to_color/image_raw", 4)),
        with_info_(with_info) {
    if (with_info) info = nh.advertise<sensor_msgs::CameraInfo>("/" + ns + "/" + camera + "/color/camera_info", 4);
  }
  bool connected() const {
    return rgb.getNumSubscribers() > 0 && depth.getNumSubscribers() > 0 && (!with_info_ || info.getNumSubscribers() > 0);
  }
  void send(const sensor_msgs::Image& c, const sensor_msgs::Image& d, const sensor_msgs::CameraInfo* i = nullptr) {
    if (i) info.publish(*i);
    rgb.publish(c);
    depth.publish(d);
  }
  ros::Publisher rgb, depth, info;
  bool with_info_;
};

// Waits for the status that follows `before` ones; "" on timeout.
inline std::string next_status(Outs& out, size_t before, double timeout_s = kFrameS) {
  if (!out.status.wait_for(before + 1, timeout_s)) return "";
  return out.status.messages()[before].data;
}

struct Files {
  fs::path rgb, depth, weights;
  cv::Mat rgb_img, depth_img;
};

#define GRASP_ROS_FILES(f)                                                                     \
  GRASP_SHARED_FILE(f##_rgb, std::string("data/cornell/01/") + kOkSample + "r.png");          \
  GRASP_SHARED_FILE(f##_depth, std::string("data/cornell/01/") + kOkSample + "d.tiff");       \
  GRASP_SHARED_FILE(f##_weights, "weights/ginnet_authors_epoch06.safetensors");               \
  Files f{f##_rgb, f##_depth, f##_weights, read_rgb(f##_rgb), cv::imread(f##_depth.string(), cv::IMREAD_UNCHANGED)}

// `grasp ros-node`'s flags for the Cornell frames: the weights, one centre crop, the left Baxter arm;
// then `extra`.
inline std::vector<std::string> node_args(const Files& f, std::vector<std::string> extra) {
  std::vector<std::string> a{"--checkpoint", f.weights.string(), "--crop", "center", "--robot",
                             repo("configs/robots/baxter_left.yaml").string()};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

// The node's ~private parameters under /NS/grasp for the Cornell frames, as node_args gives them as
// flags (the weights, one centre crop, the left Baxter arm), then `extra` (name, value).
inline void set_private_params(const std::string& ns, const Files& f,
                               const std::vector<std::pair<std::string, std::string>>& extra) {
  ros::param::set("/" + ns + "/grasp/checkpoint", f.weights.string());
  ros::param::set("/" + ns + "/grasp/robot", repo("configs/robots/baxter_left.yaml").string());
  ros::param::set("/" + ns + "/grasp/crop", std::string("center"));
  for (const auto& [name, value] : extra) ros::param::set("/" + ns + "/grasp/" + name, value);
}

// The metres camera of the Cornell frames and `grasp plan`'s reference through it (callers assert
// that it plans ok): const auto [camera_yaml, cam, ref] = metres_scene(s, f);
struct MetresScene {
  fs::path camera_yaml;
  grasp::robot::Camera cam;
  Reference ref;
};
inline MetresScene metres_scene(const Scratch& s, const Files& f) {
  const fs::path yaml = repo(kMetresCamera);
  return {yaml, grasp::robot::Camera::load(yaml.string()), reference_plan(s, f.weights, f.rgb, f.depth, yaml, "ok")};
}

inline void wait_up(NodeProcess& node, const std::function<bool()>& connected) {
  const bool ok = wait_until([&] { return !node.running() || connected(); }, kNodeStartS);
  ASSERT_TRUE(node.running()) << "the node exited:\n" << node.log();
  ASSERT_TRUE(ok) << "no connection within " << kNodeStartS << " s:\n" << node.log();
}

}  // namespace grasp::testing::rosnode
