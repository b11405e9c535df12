// `grasp ros-node` the ROS way and in a misbehaving world, against a real rosmaster on loopback:
// parameters, camera_info + tf2 instead of the camera YAML, tf frames, marker, annotated image and
// diagnostics; tf late or missing, a stalled camera, malformed messages, the safety envelope, and the
// master killed and restarted.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <thread>

#include <baxter_core_msgs/JointCommand.h>
#include <diagnostic_msgs/DiagnosticArray.h>
#include <opencv2/imgcodecs.hpp>
#include <sensor_msgs/CameraInfo.h>
#include <std_msgs/String.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>
#include <visualization_msgs/Marker.h>

#include "robot/camera.h"
#include "robot/pose_math.h"
#include "rosnode/ros_test_helpers.h"
#include "support/ros_node_harness.h"
#include "support/shared.h"

namespace {

using namespace grasp::testing;
using namespace grasp::testing::rosnode;

// No flag at all: everything from ~private parameters; intrinsics from camera_info and the camera pose
// from tf (the YAML's values sent that way) give `grasp plan`'s targets; the grasp is also a tf frame,
// a Marker (its corners around the plan's base point) and an annotated image; /diagnostics reports it.
TEST(RosConventions, ParametersCameraInfoAndTfGiveTheTargetsOfGraspPlan) {
  GRASP_ROS_FILES(f);
  Scratch s("rosconv_params");
  const auto [camera_yaml, cam, ref] = metres_scene(s, f);
  ASSERT_EQ(ref.plan["status"], "ok") << ref.plan.dump();

  RosSession& rs = session();
  ros::NodeHandle nh;
  const std::string ns = "conv";
  set_private_params(ns, f, {{"command", "grasp"}});
  send_static(cam.T_base_camera, "conv_camera");
  tf2_ros::Buffer buffer;
  tf2_ros::TransformListener listener(buffer);
  Outs out(nh, ns);
  Ins in(nh, ns, /*with_info=*/true);
  NodeProcess node(rs, s.dir, ns, {});
  wait_up(node, [&] { return in.connected() && out.connected(true); });

  const ros::Time stamp(1700001000, 0);
  const sensor_msgs::CameraInfo info = camera_info(cam, stamp, "conv_camera");
  in.send(image_message(f.rgb_img, "rgb8", stamp, "conv_camera"), image_message(f.depth_img, "32FC1", stamp, "conv_camera"),
          &info);
  const std::string status = next_status(out, 0);
  ASSERT_EQ(status.rfind("ok: ", 0), 0u) << status << "\n" << node.log();
  ASSERT_TRUE(out.grasp.wait_for(1, kFrameS) && out.pregrasp.wait_for(1, kFrameS) && out.command.wait_for(1, kFrameS) &&
              out.marker.wait_for(1, kFrameS) && out.image.wait_for(1, kFrameS))
      << node.log();
  expect_joint_target(out.grasp.messages()[0], ref.plan["targets"]["grasp"], stamp, "grasp", 1e-6);
  expect_joint_target(out.pregrasp.messages()[0], ref.plan["targets"]["pregrasp"], stamp, "pregrasp", 1e-6);

  // tf: grasp and pregrasp in the base frame, at the image stamp.
  const json& pos = ref.plan["target_pose"]["position"];
  std::string err;
  ASSERT_TRUE(buffer.canTransform(baxter().base_frame(), "grasp", stamp, ros::Duration(10), &err)) << err;
  const geometry_msgs::TransformStamped g = buffer.lookupTransform(baxter().base_frame(), "grasp", stamp);
  EXPECT_NEAR(g.transform.translation.x, pos[0].get<double>(), 1e-6);
  EXPECT_NEAR(g.transform.translation.y, pos[1].get<double>(), 1e-6);
  EXPECT_NEAR(g.transform.translation.z, pos[2].get<double>(), 1e-6);
  EXPECT_TRUE(buffer.canTransform(baxter().base_frame(), "pregrasp", stamp, ros::Duration(10), &err)) << err;

  // The marker: a closed line strip of the rectangle, centred on the plan's base point.
  const visualization_msgs::Marker mk = out.marker.messages()[0];
  EXPECT_EQ(mk.header.frame_id, baxter().base_frame());
  EXPECT_EQ(mk.type, visualization_msgs::Marker::LINE_STRIP);
  ASSERT_EQ(mk.points.size(), 5u);
  EXPECT_DOUBLE_EQ(mk.points[0].x, mk.points[4].x);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int k = 0; k < 4; ++k) mean += Eigen::Vector3d(mk.points[k].x, mk.points[k].y, mk.points[k].z) / 4;
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(mean[k], ref.plan["base_point_m"][k].get<double>(), 1e-6) << k;

  // The annotated image: the colour frame with the rectangle drawn in green, saved.
  const sensor_msgs::Image im = out.image.messages()[0];
  ASSERT_EQ(im.encoding, "rgb8");
  ASSERT_EQ(int(im.width), f.rgb_img.cols);
  ASSERT_EQ(int(im.height), f.rgb_img.rows);
  const cv::Mat shown(int(im.height), int(im.width), CV_8UC3, const_cast<uint8_t*>(im.data.data()), im.step);
  cv::Mat diff;
  cv::absdiff(shown, f.rgb_img, diff);
  cv::Mat changed;
  cv::cvtColor(diff, changed, cv::COLOR_RGB2GRAY);
  const int n_changed = cv::countNonZero(changed);
  EXPECT_GT(n_changed, 100) << "no rectangle drawn";
  EXPECT_LT(n_changed, 20000) << "more than a rectangle changed";
  cv::Mat bgr;
  cv::cvtColor(shown, bgr, cv::COLOR_RGB2BGR);
  ASSERT_TRUE(cv::imwrite((s.dir / "grasp_image.png").string(), bgr));
  if (const char* dir = std::getenv("GRASP_WRITE_FIGURES")) {  // docs/figures/ros_grasp_image.png, on request
    ASSERT_TRUE(cv::imwrite((fs::path(dir) / "ros_grasp_image.png").string(), bgr));
  }

  // /diagnostics: this node's entry with the frame counted.
  const std::string name = "/" + ns + "/grasp: grasp planning";
  const auto has_ok_frame = [&] {
    for (const auto& a : out.diagnostics.messages())
      for (const auto& st : a.status)
        if (st.name == name)
          for (const auto& kv : st.values)
            if (kv.key == "frames ok" && kv.value == "1" && st.message == "ok") return true;
    return false;
  };
  EXPECT_TRUE(wait_until(has_ok_frame, 10)) << out.diagnostics.count() << " diagnostics messages";
  EXPECT_EQ(node.stop(), 0) << node.log();
}

// tf late: the lookup waits (up to --tf-timeout-s) for a transform sent after the frame; tf missing:
// status no_transform after the timeout, nothing published or commanded.
TEST(RosConventions, TfLateWaitsAndTfMissingIsNoTransform) {
  GRASP_ROS_FILES(f);
  const grasp::robot::Camera cam = grasp::robot::Camera::load(repo(kMetresCamera).string());
  Scratch s("rosconv_tf");
  RosSession& rs = session();
  ros::NodeHandle nh;
  const std::string ns = "tflate";
  Outs out(nh, ns);
  Ins in(nh, ns, true);
  NodeProcess node(rs, s.dir, ns, node_args(f, {"--command", "grasp", "--tf-timeout-s", "3"}));
  wait_up(node, [&] { return in.connected() && out.connected(true); });
  const ros::Time t1(1700002000, 0);
  const sensor_msgs::CameraInfo i1 = camera_info(cam, t1, "late_camera");
  in.send(image_message(f.rgb_img, "rgb8", t1, "late_camera"), image_message(f.depth_img, "32FC1", t1, "late_camera"), &i1);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  send_static(cam.T_base_camera, "late_camera");
  const std::string late = next_status(out, 0);
  EXPECT_EQ(late.rfind("ok: ", 0), 0u) << late << "\n" << node.log();
  ASSERT_TRUE(out.command.wait_for(1, kFrameS));

  const ros::Time t2(1700002001, 0);
  const sensor_msgs::CameraInfo i2 = camera_info(cam, t2, "missing_camera");
  const auto sent = SteadyClock::now();
  in.send(image_message(f.rgb_img, "rgb8", t2, "missing_camera"),
          image_message(f.depth_img, "32FC1", t2, "missing_camera"), &i2);
  const std::string missing = next_status(out, 1);
  EXPECT_EQ(missing.rfind("no_transform: base <- missing_camera", 0), 0u) << missing;
  EXPECT_GE(std::chrono::duration<double>(SteadyClock::now() - sent).count(), 2.9);
  std::this_thread::sleep_for(std::chrono::duration<double>(kQuietS));
  EXPECT_EQ(out.grasp.count(), 1u);
  EXPECT_EQ(out.command.count(), 1u);
  EXPECT_EQ(node.stop(), 0) << node.log();
}

// A camera that stalls: after --stale-after-s without a new set, status stale, and the command repeater
// stops re-sending the target of the old frames; when frames return, planning resumes.
TEST(RosConventions, StalledCameraIsStaleAndCommandsNothing) {
  GRASP_ROS_FILES(f);
  Scratch s("rosconv_stale");
  RosSession& rs = session();
  ros::NodeHandle nh;
  const std::string ns = "stale";
  Outs out(nh, ns);
  Ins in(nh, ns, false);
  NodeProcess node(rs, s.dir, ns,
                   node_args(f, {"--camera", repo(kMetresCamera).string(), "--command", "grasp",
                                  "--command-repeat-hz", "20", "--command-hold-s", "60", "--stale-after-s", "1"}));
  wait_up(node, [&] { return in.connected() && out.connected(true); });
  sensor_msgs::Image c = image_message(f.rgb_img, "rgb8", ros::Time(0)), d = image_message(f.depth_img, "32FC1", ros::Time(0));
  std::atomic<bool> streaming{true};
  std::atomic<int> sent{0};
  std::thread camera([&] {
    while (streaming) {
      c.header.stamp = d.header.stamp = ros::Time(1700003000, 0) + ros::Duration(0.2 * sent);
      in.send(c, d);
      ++sent;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  });
  const auto has = [&](const std::string& word, size_t from) {
    const auto m = out.status.messages();
    for (size_t i = from; i < m.size(); ++i)
      if (m[i].data.rfind(word, 0) == 0) return true;
    return false;
  };
  EXPECT_TRUE(wait_until([&] { return has("ok: ", 0); }, kFrameS)) << node.log();
  streaming = false;
  camera.join();
  ASSERT_TRUE(wait_until([&] { return has("stale: ", 0); }, kFrameS)) << out.last_status() << "\n" << node.log();
  const size_t grasps = out.grasp.count();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // a repeat already in flight
  const size_t commands = out.command.count();
  EXPECT_GT(commands, 0u);
  std::this_thread::sleep_for(std::chrono::duration<double>(kQuietS));
  EXPECT_EQ(out.command.count(), commands) << "the command repeater still sends the old target";
  EXPECT_EQ(out.grasp.count(), grasps);

  const size_t before = out.status.count();
  streaming = true;
  std::thread camera2([&] {
    while (streaming) {
      c.header.stamp = d.header.stamp = ros::Time(1700003100, 0) + ros::Duration(0.2 * sent);
      in.send(c, d);
      ++sent;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  });
  EXPECT_TRUE(wait_until([&] { return has("ok: ", before); }, kFrameS)) << node.log();
  streaming = false;
  camera2.join();
  EXPECT_EQ(node.stop(), 0) << node.log();
}

// Malformed messages are statuses only: never a crash, a joint target or a command.
TEST(RosConventions, MalformedMessagesAreStatusesOnly) {
  GRASP_ROS_FILES(f);
  const grasp::robot::Camera cam = grasp::robot::Camera::load(repo(kMetresCamera).string());
  Scratch s("rosconv_malformed");
  RosSession& rs = session();
  ros::NodeHandle nh;
  const std::string ns = "malformed";
  send_static(cam.T_base_camera, "mal_camera");
  Outs out(nh, ns);
  Ins in(nh, ns, true);
  NodeProcess node(rs, s.dir, ns, node_args(f, {"--command", "grasp", "--stale-after-s", "0"}));
  wait_up(node, [&] { return in.connected() && out.connected(true); });
  int k = 0;
  const auto frame = [&](sensor_msgs::Image c, sensor_msgs::Image d, sensor_msgs::CameraInfo i) {
    const ros::Time t(1700004000 + k++, 0);
    c.header.stamp = d.header.stamp = i.header.stamp = t;
    c.header.frame_id = d.header.frame_id = i.header.frame_id = "mal_camera";
    const size_t before = out.status.count();
    in.send(c, d, &i);
    return next_status(out, before);
  };
  const sensor_msgs::Image good_c = image_message(f.rgb_img, "rgb8", ros::Time(0));
  const sensor_msgs::Image good_d = image_message(f.depth_img, "32FC1", ros::Time(0));
  const sensor_msgs::CameraInfo good_i = camera_info(cam, ros::Time(0), "mal_camera");

  sensor_msgs::Image short_c = good_c;
  short_c.data.resize(short_c.data.size() / 2);  // step x height != data size
  std::string st = frame(short_c, good_d, good_i);
  EXPECT_EQ(st.rfind("bad_frame: ", 0), 0u) << st;
  EXPECT_NE(st.find("bytes of data"), std::string::npos) << st;

  sensor_msgs::Image empty_c = good_c, empty_d = good_d;
  empty_c.width = empty_c.height = empty_d.width = empty_d.height = 0;
  empty_c.data.clear();
  empty_d.data.clear();
  st = frame(empty_c, empty_d, good_i);
  EXPECT_EQ(st.rfind("bad_frame: ", 0), 0u) << st;

  sensor_msgs::CameraInfo zero_f = good_i;
  zero_f.K = {0, 0, 320, 0, 0, 240, 0, 0, 1};
  zero_f.P = {0, 0, 320, 0, 0, 0, 240, 0, 0, 0, 1, 0};
  st = frame(good_c, good_d, zero_f);
  EXPECT_EQ(st.rfind("bad_frame: ", 0), 0u) << st;
  EXPECT_NE(st.find("focal"), std::string::npos) << st;

  cv::Mat nan_depth(f.depth_img.size(), CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  st = frame(good_c, image_message(nan_depth, "32FC1", ros::Time(0)), good_i);
  EXPECT_EQ(st.rfind("bad_frame: ", 0), 0u) << st;

  std::this_thread::sleep_for(std::chrono::duration<double>(kQuietS));
  EXPECT_EQ(out.grasp.count(), 0u);
  EXPECT_EQ(out.command.count(), 0u);
  // Still alive and planning: a good set plans ok.
  st = frame(good_c, good_d, good_i);
  EXPECT_EQ(st.rfind("ok: ", 0), 0u) << st << "\n" << node.log();
  EXPECT_TRUE(node.running());
  EXPECT_EQ(node.stop(), 0) << node.log();
}

// The workspace box: an ok plan whose tool position lies outside is refused with its word, and
// nothing but the status goes out.
TEST(RosConventions, OutsideTheWorkspaceBoxIsRefused) {
  GRASP_ROS_FILES(f);
  Scratch s("rosconv_box");
  RosSession& rs = session();
  ros::NodeHandle nh;
  const std::string ns = "box";
  Outs out(nh, ns);
  Ins in(nh, ns, false);
  // The pcd0153 grasp lies at z = -0.055 m in the base frame: a box above the table at z >= 0 excludes it.
  NodeProcess node(rs, s.dir, ns,
                   node_args(f, {"--camera", repo(kMetresCamera).string(), "--command", "grasp",
                                  "--workspace-min", "0,-1,0", "--workspace-max", "1.2,1,1"}));
  wait_up(node, [&] { return in.connected() && out.connected(true); });
  const ros::Time t(1700005000, 0);
  in.send(image_message(f.rgb_img, "rgb8", t), image_message(f.depth_img, "32FC1", t));
  const std::string st = next_status(out, 0);
  EXPECT_EQ(st.rfind("outside_workspace: grasp tool position", 0), 0u) << st << "\n" << node.log();
  std::this_thread::sleep_for(std::chrono::duration<double>(kQuietS));
  EXPECT_EQ(out.grasp.count(), 0u);
  EXPECT_EQ(out.pose.count(), 0u);
  EXPECT_EQ(out.command.count(), 0u);
  EXPECT_EQ(node.stop(), 0) << node.log();
}

// The master is killed and a new one started on the same port: the node registers again and plans the
// next frame; nothing is commanded in between.
TEST(RosConventions, MasterKilledAndRestartedTheNodeRegistersAgain) {
  GRASP_ROS_FILES(f);
  Scratch s("rosconv_master");
  RosSession& rs = session();
  ros::NodeHandle nh;
  const std::string ns = "restart";
  auto out = std::make_unique<Outs>(nh, ns);
  auto in = std::make_unique<Ins>(nh, ns, false);
  NodeProcess node(rs, s.dir, ns, node_args(f, {"--camera", repo(kMetresCamera).string(), "--command", "grasp"}));
  wait_up(node, [&] { return in->connected() && out->connected(true); });
  in->send(image_message(f.rgb_img, "rgb8", ros::Time(1700006000, 0)),
           image_message(f.depth_img, "32FC1", ros::Time(1700006000, 0)));
  ASSERT_EQ(next_status(*out, 0).rfind("ok: ", 0), 0u) << node.log();

  rs.kill_master();
  std::this_thread::sleep_for(std::chrono::seconds(2));
  ASSERT_TRUE(rs.restart_master()) << "the new master does not answer";
  // This process registers again too (its own handles made anew).
  in.reset();
  out.reset();
  out = std::make_unique<Outs>(nh, ns);
  in = std::make_unique<Ins>(nh, ns, false);
  const auto restarted = SteadyClock::now();
  wait_up(node, [&] { return in->connected() && out->connected(true); });
  const double reconnect_s = std::chrono::duration<double>(SteadyClock::now() - restarted).count();
  EXPECT_LT(reconnect_s, 10) << node.log();
  EXPECT_EQ(out->command.count(), 0u) << "commanded before a new frame";
  in->send(image_message(f.rgb_img, "rgb8", ros::Time(1700006010, 0)),
           image_message(f.depth_img, "32FC1", ros::Time(1700006010, 0)));
  const std::string st = next_status(*out, 0);
  EXPECT_EQ(st.rfind("ok: ", 0), 0u) << st << "\n" << node.log();
  EXPECT_TRUE(out->command.wait_for(1, kFrameS));
  EXPECT_TRUE(node.wait_for_log("registering again", 5)) << node.log();
  EXPECT_EQ(node.stop(), 0) << node.log();
}

}  // namespace
