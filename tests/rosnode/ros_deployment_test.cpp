// The node as it is deployed and left running, against a real rosmaster on loopback: started by
// roslaunch from launch/grasp.launch, loaded by the nodelet tool into a manager, fed over compressed
// transport, flooded at 60 Hz, and refusing unsafe commands (joint margin, joint step) live.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <fstream>
#include <thread>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <sensor_msgs/CompressedImage.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include "rosnode/ros_test_helpers.h"

namespace {

using namespace grasp::testing;
using namespace grasp::testing::rosnode;

// What ROS needs to find the package (package.xml, nodelet_plugins.xml) and its built files: the
// source folder on ROS_PACKAGE_PATH, the build folder on CMAKE_PREFIX_PATH (docs/ros.md).
// Their INFO lines go to stdout line by line (a file, not a terminal: block-buffered otherwise).
std::map<std::string, std::string> package_env() {
  return {{"ROS_PACKAGE_PATH", GRASP_SOURCE_DIR},
          {"CMAKE_PREFIX_PATH", fs::path(GRASP_BINARY).parent_path().string()},
          {"ROSCONSOLE_STDOUT_LINE_BUFFERED", "1"}};
}

// The value of `key` in this node's /diagnostics entry (the newest that has it); "" when none has.
std::string diagnostic(Outs& out, const std::string& node_name, const std::string& key) {
  const auto all = out.diagnostics.messages();
  for (auto a = all.rbegin(); a != all.rend(); ++a)
    for (const auto& st : a->status)
      if (st.name == node_name + ": grasp planning")
        for (const auto& kv : st.values)
          if (kv.key == key) return kv.value;
  return "";
}

// The status published after the first `before` ones that starts with `word`; "" on timeout.
std::string status_starting(Outs& out, size_t before, const std::string& word, double timeout_s = kFrameS) {
  std::string found;
  wait_until(
      [&] {
        const auto m = out.status.messages();
        for (size_t i = before; i < m.size(); ++i)
          if (m[i].data.rfind(word, 0) == 0) return found = m[i].data, true;
        return false;
      },
      timeout_s);
  return found;
}

Eigen::Isometry3d shifted(Eigen::Isometry3d T, double dx_m) {
  T.translation().x() += dx_m;
  return T;
}

// Resident memory of a process, in kB (VmRSS of /proc/PID/status); -1 when unreadable.
long rss_kb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[std::min(v.size() - 1, size_t(q * double(v.size() - 1) + 0.5))];
}

// roslaunch starts the node from launch/grasp.launch with the RealSense driver's topics remapped (a
// camera namespace of its own), camera_info and tf: the launch file's parameters reach ~private, the
// node plans `grasp plan`'s targets and commands them; SIGINT to roslaunch stops it.
TEST(RosDeployment, RoslaunchStartsTheNodeFromTheLaunchFileAndItPlans) {
  GRASP_ROS_FILES(f);
  ASSERT_EQ(access("/usr/bin/roslaunch", X_OK), 0) << "roslaunch not found (Debian python3-roslaunch)";
  Scratch s("rosdeploy_launch");
  const auto [camera_yaml, cam, ref] = metres_scene(s, f);
  ASSERT_EQ(ref.plan["status"], "ok") << ref.plan.dump();
  RosSession& rs = session();
  ros::NodeHandle nh;
  const std::string ns = "launch";  // ROS_NAMESPACE: the whole launch file pushed down, as `__ns:=` would
  send_static(cam.T_base_camera, "launch_camera");
  Outs out(nh, ns);
  Ins in(nh, ns, /*with_info=*/true, "realsense");
  auto env = package_env();
  env["ROS_NAMESPACE"] = "/" + ns;
  NodeProcess node(rs, s.dir,
                   {"/usr/bin/roslaunch", repo("launch/grasp.launch").string(), "checkpoint:=" + f.weights.string(),
                    "robot:=" + repo("configs/robots/baxter_left.yaml").string(), "camera_ns:=realsense",
                    "crop:=center", "command:=grasp"},
                   env);
  wait_up(node, [&] { return in.connected() && out.connected(true); });
  const ros::Time stamp(1700011000, 0);
  const sensor_msgs::CameraInfo info = camera_info(cam, stamp, "launch_camera");
  in.send(image_message(f.rgb_img, "rgb8", stamp, "launch_camera"),
          image_message(f.depth_img, "32FC1", stamp, "launch_camera"), &info);
  const std::string st = next_status(out, 0);
  ASSERT_EQ(st.rfind("ok: ", 0), 0u) << st << "\n" << node.log();
  ASSERT_TRUE(out.grasp.wait_for(1, kFrameS) && out.command.wait_for(1, kFrameS)) << node.log();
  expect_joint_target(out.grasp.messages()[0], ref.plan["targets"]["grasp"], stamp, "grasp", 1e-6);
  // The node is the launch file's (its name, its parameters).
  EXPECT_TRUE(wait_until([&] { return diagnostic(out, "/" + ns + "/grasp_node", "frames ok") == "1"; }, 10))
      << out.diagnostics.count() << " diagnostics messages\n" << node.log();
  double margin = 0;
  EXPECT_TRUE(ros::param::get("/" + ns + "/grasp_node/joint_margin_rad", margin));
  EXPECT_DOUBLE_EQ(margin, 0.02);
  EXPECT_EQ(node.stop(30), 0) << node.log();
  EXPECT_FALSE(node.stop_timed_out()) << "roslaunch did not stop on SIGINT";
}

// The nodelet tool loads ginnet_grasp/GraspNodelet (pluginlib: package.xml's export, nodelet_plugins.xml,
// build/lib/libgrasp_nodelet.so) into a manager, where it plans what `grasp plan` plans; unloading it
// and stopping the manager end cleanly.
TEST(RosDeployment, NodeletToolLoadsTheNodeletIntoAManagerAndItPlans) {
  GRASP_ROS_FILES(f);
  const fs::path nodelet_tool = "/usr/lib/nodelet/nodelet";
  ASSERT_TRUE(fs::exists(nodelet_tool)) << nodelet_tool << " not found (Debian libnodeletlib-tools)";
  const fs::path camera_yaml = repo(kMetresCamera);
  Scratch s("rosdeploy_nodelet");
  const Reference ref = reference_plan(s, f.weights, f.rgb, f.depth, camera_yaml, "ok");
  ASSERT_EQ(ref.plan["status"], "ok") << ref.plan.dump();
  RosSession& rs = session();
  ros::NodeHandle nh;
  const std::string ns = "nodelets";
  set_private_params(ns, f, {{"camera", camera_yaml.string()}});
  Outs out(nh, ns);
  Ins in(nh, ns, false);
  fs::create_directories(s.dir / "manager");
  NodeProcess manager(rs, s.dir / "manager", {nodelet_tool.string(), "manager", "__name:=manager", "__ns:=/" + ns},
                      package_env());
  NodeProcess load(rs, s.dir,
                   {nodelet_tool.string(), "load", "ginnet_grasp/GraspNodelet", "/" + ns + "/manager", "__name:=grasp",
                    "__ns:=/" + ns},
                   package_env());
  wait_up(load, [&] { return in.connected() && out.connected(false); });
  ASSERT_TRUE(manager.running()) << manager.log();
  const ros::Time stamp(1700012000, 0);
  in.send(image_message(f.rgb_img, "rgb8", stamp), image_message(f.depth_img, "32FC1", stamp));
  const std::string st = next_status(out, 0);
  ASSERT_EQ(st.rfind("ok: ", 0), 0u) << st << "\nmanager:\n" << manager.log() << "\nload:\n" << load.log();
  ASSERT_TRUE(out.grasp.wait_for(1, kFrameS) && out.pregrasp.wait_for(1, kFrameS));
  expect_joint_target(out.grasp.messages()[0], ref.plan["targets"]["grasp"], stamp, "grasp");
  expect_joint_target(out.pregrasp.messages()[0], ref.plan["targets"]["pregrasp"], stamp, "pregrasp");
  // It runs inside the manager's process (its log), not in the loader's.
  EXPECT_TRUE(manager.wait_for_log("ros-node: synchronising /" + ns + "/camera/color/image_raw", 5)) << manager.log();
  EXPECT_EQ(load.stop(30), 0) << load.log();  // unloads the nodelet from the manager
  EXPECT_TRUE(wait_until([&] { return !out.connected(false); }, 30)) << "the nodelet still publishes after unloading";
  EXPECT_EQ(manager.stop(30), 0) << manager.log();
  EXPECT_FALSE(manager.stop_timed_out());
}

// compressed transport: PNG colour on .../image_raw/compressed and a compressedDepth PNG of millimetres
// on .../image_raw/compressedDepth (the RealSense driver's formats) give the targets of the same pixels
// as files; undecodable bytes are a bad_frame status only.
TEST(RosDeployment, CompressedTransportGivesTheTargetsOfTheSamePixels) {
  GRASP_ROS_FILES(f);
  Scratch s("rosdeploy_compressed");
  cv::Mat metres = f.depth_img.clone(), mm;
  cv::patchNaNs(metres, 0);
  metres.convertTo(mm, CV_16UC1, 1000.0);
  const fs::path mm_png = s.dir / "depth_mm.png";
  ASSERT_TRUE(cv::imwrite(mm_png.string(), mm));
  const fs::path mm_camera = repo("configs/cameras/realsense_d435_640x480.yaml");  // depth_scale 0.001
  const Reference ref = reference_plan(s, f.weights, f.rgb, mm_png, mm_camera, "mm");
  ASSERT_EQ(ref.plan["status"], "ok") << ref.plan.dump();

  RosSession& rs = session();
  ros::NodeHandle nh;
  const std::string ns = "compressed";
  Outs out(nh, ns);
  ros::Publisher colour = nh.advertise<sensor_msgs::CompressedImage>("/" + ns + "/camera/color/image_raw/compressed", 4);
  ros::Publisher depth =
      nh.advertise<sensor_msgs::CompressedImage>("/" + ns + "/camera/aligned_depth_to_color/image_raw/compressedDepth", 4);
  NodeProcess node(rs, s.dir, ns,
                   node_args(f, {"--camera", mm_camera.string(), "--transport", "compressed",
                                  "--stale-after-s", "0"}));
  wait_up(node, [&] { return colour.getNumSubscribers() > 0 && depth.getNumSubscribers() > 0 && out.connected(false); });

  sensor_msgs::CompressedImage c, d;
  cv::Mat bgr;
  cv::cvtColor(f.rgb_img, bgr, cv::COLOR_RGB2BGR);
  c.format = "rgb8; png compressed bgr8";
  ASSERT_TRUE(cv::imencode(".png", bgr, c.data));
  std::vector<uint8_t> png;
  ASSERT_TRUE(cv::imencode(".png", mm, png));
  d.format = "16UC1; compressedDepth png";
  d.data.assign(12, 0);  // the compressedDepth header: format 0 (PNG), two quantisation floats unused for 16UC1
  d.data.insert(d.data.end(), png.begin(), png.end());
  const ros::Time stamp(1700013000, 0);
  c.header.stamp = d.header.stamp = stamp;
  c.header.frame_id = d.header.frame_id = "camera_color_optical_frame";
  colour.publish(c);
  depth.publish(d);
  const std::string st = next_status(out, 0);
  ASSERT_EQ(st.rfind("ok: ", 0), 0u) << st << "\n" << node.log();
  ASSERT_TRUE(out.grasp.wait_for(1, kFrameS) && out.pregrasp.wait_for(1, kFrameS));
  expect_joint_target(out.grasp.messages()[0], ref.plan["targets"]["grasp"], stamp, "grasp");
  expect_joint_target(out.pregrasp.messages()[0], ref.plan["targets"]["pregrasp"], stamp, "pregrasp");

  sensor_msgs::CompressedImage junk = c;
  junk.data = {0x89, 'P', 'N', 'G', 1, 2, 3};
  junk.header.stamp = d.header.stamp = stamp + ros::Duration(1);
  colour.publish(junk);
  depth.publish(d);
  const std::string bad = status_starting(out, 1, "bad_frame: ");
  EXPECT_NE(bad.find("/" + ns + "/camera/color/image_raw/compressed"), std::string::npos) << bad << "\n" << node.log();
  std::this_thread::sleep_for(std::chrono::duration<double>(kQuietS));
  EXPECT_EQ(out.grasp.count(), 1u);
  EXPECT_TRUE(node.running());
  EXPECT_EQ(node.stop(), 0) << node.log();
}

// The safety envelope, live: joints closer to their limits than --joint-margin-rad, and a step larger
// than --max-joint-step-rad from the last commanded target, are refused with their status words and
// diagnostics entries; nothing is published or commanded for them, and the step is measured from the
// last target actually commanded (a frame like the first one is commanded again).
TEST(RosDeployment, JointMarginAndJointStepAreRefusedLive) {
  GRASP_ROS_FILES(f);
  const grasp::robot::Camera cam = grasp::robot::Camera::load(repo(kMetresCamera).string());
  Scratch s("rosdeploy_envelope");
  fs::create_directories(s.dir / "margin");
  fs::create_directories(s.dir / "step");
  RosSession& rs = session();
  ros::NodeHandle nh;
  send_static(cam.T_base_camera, "step_cam_a");
  // The same scene seen from a camera 5 cm farther along the base x axis: every target moves 5 cm.
  send_static(shifted(cam.T_base_camera, 0.05), "step_cam_b");
  const std::vector<std::string> common = node_args(f, {"--command", "grasp",
                                        "--command-repeat-hz", "0", "--stale-after-s", "0", "--diagnostics-hz", "5"});
  Outs margin_out(nh, "margin"), step_out(nh, "step");
  Ins margin_in(nh, "margin", true), step_in(nh, "step", true);
  auto args = [&](std::vector<std::string> extra) {
    extra.insert(extra.begin(), common.begin(), common.end());
    return extra;
  };
  NodeProcess margin_node(rs, s.dir / "margin", "margin", args({"--joint-margin-rad", "1.5"}));
  NodeProcess step_node(rs, s.dir / "step", "step", args({"--max-joint-step-rad", "0.01"}));
  wait_up(margin_node, [&] { return margin_in.connected() && margin_out.connected(true); });
  wait_up(step_node, [&] { return step_in.connected() && step_out.connected(true); });
  const auto send = [&](Ins& in, const std::string& frame, const ros::Time& t) {
    const sensor_msgs::CameraInfo i = camera_info(cam, t, frame);
    in.send(image_message(f.rgb_img, "rgb8", t, frame), image_message(f.depth_img, "32FC1", t, frame), &i);
  };

  send(margin_in, "step_cam_a", ros::Time(1700014000, 0));
  const std::string m = next_status(margin_out, 0);
  EXPECT_EQ(m.rfind("joint_margin: ", 0), 0u) << m << "\n" << margin_node.log();

  send(step_in, "step_cam_a", ros::Time(1700014001, 0));
  ASSERT_EQ(next_status(step_out, 0).rfind("ok: ", 0), 0u) << step_node.log();
  ASSERT_TRUE(step_out.command.wait_for(1, kFrameS));
  send(step_in, "step_cam_b", ros::Time(1700014002, 0));
  const std::string step = next_status(step_out, 1);
  EXPECT_EQ(step.rfind("joint_step: ", 0), 0u) << step << "\n" << step_node.log();
  send(step_in, "step_cam_a", ros::Time(1700014003, 0));
  const std::string again = next_status(step_out, 2);
  EXPECT_EQ(again.rfind("ok: ", 0), 0u) << again;
  ASSERT_TRUE(step_out.command.wait_for(2, kFrameS));
  std::this_thread::sleep_for(std::chrono::duration<double>(kQuietS));

  EXPECT_EQ(margin_out.grasp.count(), 0u);
  EXPECT_EQ(margin_out.command.count(), 0u);
  EXPECT_EQ(step_out.grasp.count(), 2u);
  ASSERT_EQ(step_out.command.count(), 2u) << "the refused step was commanded";
  EXPECT_EQ(step_out.command.messages()[0].command, step_out.command.messages()[1].command);
  EXPECT_TRUE(wait_until([&] { return diagnostic(margin_out, "/margin/grasp", "status joint_margin") == "1"; }, 10));
  EXPECT_TRUE(wait_until([&] { return diagnostic(step_out, "/step/grasp", "status joint_step") == "1"; }, 10));
  EXPECT_EQ(margin_node.stop(), 0) << margin_node.log();
  EXPECT_EQ(step_node.stop(), 0) << step_node.log();
}

// Flood: colour + depth at 60 Hz for 30 s while the node plans every newest set as fast as it can. It
// drops the sets it cannot plan (counted in /diagnostics), the frames it plans arrive as joint targets
// within 100 ms at the 99th percentile (send -> arrival, measured here), and its resident memory does
// not grow (at most 5 MB from 5 s in to the end). Bounded means no backlog: a set waits at most for the
// plan under way, so the bound is two quiet frames' latency (one set at a time, measured first) where
// this machine is slower than the one the 100 ms were measured on (a quiet frame there: under 50 ms).
TEST(RosDeployment, FloodAt60HzDropsSetsKeepsLatencyBoundedAndMemoryFlat) {
  GRASP_ROS_FILES(f);
  constexpr double kHz = 60, kSeconds = 30, kWarmS = 5;
  Scratch s("rosdeploy_flood");
  RosSession& rs = session();
  ros::NodeHandle nh;
  const std::string ns = "flood";
  Outs out(nh, ns);
  Ins in(nh, ns, false);
  NodeProcess node(rs, s.dir, ns,
                   node_args(f, {"--camera", repo(kMetresCamera).string(), "--stale-after-s", "0",
                                  "--diagnostics-hz", "2"}));
  wait_up(node, [&] { return in.connected() && out.connected(false); });
  sensor_msgs::Image c = image_message(f.rgb_img, "rgb8", ros::Time(0)), d = image_message(f.depth_img, "32FC1", ros::Time(0));
  const ros::Time base(1700015000, 0);
  c.header.stamp = d.header.stamp = base;
  in.send(c, d);  // the first plan (allocations, caches) before the clock starts
  ASSERT_TRUE(out.grasp.wait_for(1, kFrameS)) << node.log();
  // Quiet frames: one set at a time, each waited for.
  std::vector<double> quiet_ms;
  for (int q = 1; q <= 10; ++q) {
    c.header.stamp = d.header.stamp = base + ros::Duration(0.5 * q / 20);
    const size_t before = out.grasp.count();
    const auto t0 = SteadyClock::now();
    in.send(c, d);
    ASSERT_TRUE(out.grasp.wait_for(before + 1, kFrameS)) << node.log();
    quiet_ms.push_back(std::chrono::duration<double, std::milli>(out.grasp.arrival(before) - t0).count());
  }
  const double quiet = quantile(quiet_ms, 0.5), bound = std::max(100.0, 2 * quiet);
  const size_t first = out.grasp.count();

  const size_t n = size_t(kHz * kSeconds);
  std::vector<SteadyClock::time_point> sent(n);
  long rss_warm = -1;
  const auto start = SteadyClock::now();
  for (size_t k = 0; k < n; ++k) {
    std::this_thread::sleep_until(start + std::chrono::duration_cast<SteadyClock::duration>(
                                              std::chrono::duration<double>(double(k) / kHz)));
    c.header.stamp = d.header.stamp = base + ros::Duration(1.0 + double(k) / kHz);
    sent[k] = SteadyClock::now();
    in.send(c, d);
    if (rss_warm < 0 && double(k) >= kWarmS * kHz) rss_warm = rss_kb(node.pid());
  }
  const double took_s = std::chrono::duration<double>(SteadyClock::now() - start).count();
  std::this_thread::sleep_for(std::chrono::seconds(1));  // the last plan
  const long rss_end = rss_kb(node.pid());

  std::vector<double> latency_ms;
  const auto targets = out.grasp.messages();
  for (size_t i = first; i < targets.size(); ++i) {
    const double k = ((targets[i].header.stamp - base).toSec() - 1.0) * kHz;
    const size_t ki = size_t(std::llround(k));
    ASSERT_LT(ki, n);
    latency_ms.push_back(std::chrono::duration<double, std::milli>(out.grasp.arrival(i) - sent[ki]).count());
  }
  const double median = quantile(latency_ms, 0.5), p99 = quantile(latency_ms, 0.99);
  const std::string dropped = diagnostic(out, "/" + ns + "/grasp", "sets dropped (newer ones planned)");
  const std::string received = diagnostic(out, "/" + ns + "/grasp", "sets received");
  std::printf("flood: quiet frame median %.1f ms (bound %.1f ms); %zu sets sent in %.1f s (%.1f Hz); node received %s, dropped %s; %zu planned: send -> joint target "
              "median %.1f ms, p99 %.1f ms, max %.1f ms; RSS %ld kB at %.0f s, %ld kB at the end (%+ld kB)\n",
              quiet, bound, n, took_s, double(n) / took_s, received.c_str(), dropped.c_str(), latency_ms.size(), median, p99,
              latency_ms.empty() ? 0.0 : *std::max_element(latency_ms.begin(), latency_ms.end()), rss_warm, kWarmS,
              rss_end, rss_end - rss_warm);
  RecordProperty("latency_median_ms", std::to_string(median));
  RecordProperty("latency_p99_ms", std::to_string(p99));
  RecordProperty("rss_drift_kb", std::to_string(rss_end - rss_warm));

  EXPECT_GE(double(n) / took_s, 0.9 * kHz) << "the test could not send at 60 Hz";
  EXPECT_GE(latency_ms.size(), size_t(kSeconds)) << "fewer than one plan per second";
  ASSERT_FALSE(dropped.empty()) << "no diagnostics from the node";
  EXPECT_GT(std::stol(dropped), 0) << "a 60 Hz flood and nothing dropped: the node did not plan the newest set";
  EXPECT_LE(p99, bound) << "median " << median << " ms, quiet frames " << quiet << " ms";
  ASSERT_GT(rss_warm, 0);
  EXPECT_LE(rss_end - rss_warm, 5 * 1024) << "resident memory grew from " << rss_warm << " to " << rss_end << " kB";
  EXPECT_TRUE(node.running());
  EXPECT_EQ(node.stop(), 0) << node.log();
  // The node's own account of the run (receive -> publish), as it logs it on stopping.
  const std::string log = node.log();
  const size_t at = log.rfind("latency receive -> publish");
  const size_t from = at == std::string::npos ? log.size() : log.rfind('\n', at) + 1;
  std::printf("node: %s\n", log.substr(from, log.find('\n', from) - from).c_str());
}

}  // namespace
