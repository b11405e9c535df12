// `grasp ros-node` for real: a rosmaster of the test's own on 127.0.0.1 (free port, started and
// stopped here), the node as a child process, a real Cornell RGB-D pair published as sensor_msgs/Image;
// what arrives must equal `grasp predict` + `grasp plan` run on the same files, within bounded times.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <future>
#include <sstream>
#include <thread>

#include <baxter_core_msgs/JointCommand.h>
#include <geometry_msgs/PoseStamped.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/String.h>
#include <std_srvs/Trigger.h>

#include "robot/robot_model.h"
#include "support/cli_run.h"
#include "support/ros_node_harness.h"
#include "support/ros_session.h"
#include "support/shared.h"
#include "rosnode/ros_test_helpers.h"

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using namespace grasp::testing;
using namespace grasp::testing::rosnode;

class RosEnvironment : public ::testing::Environment {
 public:
  void TearDown() override { RosSession::stop(); }
};
[[maybe_unused]] ::testing::Environment* const g_env = ::testing::AddGlobalTestEnvironment(new RosEnvironment);

// The real pair, published as rgb8 + 32FC1 (metres, the camera YAML's intrinsics): the pose, both
// JointStates and the JointCommand equal `grasp plan`'s answer for `grasp predict`'s best grasp; the
// same frame again as bgr8 gives the same targets.
TEST(RosNode, RealCornellPairGivesTheJointTargetsOfGraspPlan) {
  GRASP_SHARED_FILE(rgb_file, std::string("data/cornell/01/") + kOkSample + "r.png");
  GRASP_SHARED_FILE(depth_file, std::string("data/cornell/01/") + kOkSample + "d.tiff");
  GRASP_SHARED_FILE(weights, "weights/ginnet_authors_epoch06.safetensors");
  const fs::path camera = repo("configs/cameras/realsense_d435_640x480_metres.yaml");
  Scratch s("rosnode_real");
  const Reference ref = reference_plan(s, weights, rgb_file, depth_file, camera, "ok");
  ASSERT_EQ(ref.plan["status"], "ok") << kOkSample << " no longer plans ok: " << ref.plan.dump();

  RosSession& ros_session = session();
  ros::NodeHandle nh;
  const std::string ns = "real";
  Outs out(nh, ns);
  Ins in(nh, ns, false);
  NodeProcess node(ros_session, s.dir, ns,
                   {"--checkpoint", weights.string(), "--crop", "center", "--robot", repo("configs/robots/baxter_left.yaml").string(),
                    "--camera", camera.string(), "--command", "grasp"});
  wait_up(node, [&] { return in.connected() && out.connected(true); });

  const cv::Mat rgb = read_rgb(rgb_file);
  const cv::Mat depth = cv::imread(depth_file.string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(depth.type(), CV_32FC1);
  const ros::Time stamp(1700000000, 250000000);
  const auto sent = SteadyClock::now();
  in.send(image_message(rgb, "rgb8", stamp), image_message(depth, "32FC1", stamp));
  ASSERT_TRUE(out.status.wait_for(1, kFrameS)) << "no status within " << kFrameS << " s:\n" << node.log();
  // Published before the status, on their own connections: expected, so waited for up to a frame's
  // budget (a loaded machine may deliver them after it), not the short "nothing else" watch.
  ASSERT_TRUE(out.grasp.wait_for(1, kFrameS) && out.pregrasp.wait_for(1, kFrameS) && out.pose.wait_for(1, kFrameS) &&
              out.command.wait_for(1, kFrameS))
      << out.status.messages()[0].data << "\n" << node.log();
  const double took_s = std::chrono::duration<double>(out.grasp.arrival(0) - sent).count();
  EXPECT_LT(took_s, kFrameS);

  const std::string status = out.status.messages()[0].data;
  EXPECT_EQ(status.rfind("ok: ", 0), 0u) << status;
  EXPECT_NE(status.find("stamp 1700000000.250000000"), std::string::npos) << status;
  EXPECT_NE(status.find("latency "), std::string::npos) << status;
  expect_pose(out.pose.messages()[0], ref.plan, stamp);
  expect_joint_target(out.pregrasp.messages()[0], ref.plan["targets"]["pregrasp"], stamp, "pregrasp");
  expect_joint_target(out.grasp.messages()[0], ref.plan["targets"]["grasp"], stamp, "grasp");
  const baxter_core_msgs::JointCommand cmd = out.command.messages()[0];
  EXPECT_EQ(cmd.mode, baxter_core_msgs::JointCommand::POSITION_MODE);
  ASSERT_EQ(cmd.names, baxter().joint_names());
  ASSERT_EQ(cmd.command.size(), cmd.names.size());
  for (size_t i = 0; i < cmd.names.size(); ++i)
    EXPECT_NEAR(cmd.command[i], ref.plan["targets"]["grasp"]["joints"][cmd.names[i]].get<double>(), 1e-9) << cmd.names[i];
  // The node logs the frame's latency (after publishing the status: waited for, not raced).
  EXPECT_TRUE(node.wait_for_log("latency ", kFrameS)) << node.log();

  // bgr8 colour: the same pixels, so the same targets.
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  const ros::Time stamp2(1700000001, 0);
  in.send(image_message(bgr, "bgr8", stamp2), image_message(depth, "32FC1", stamp2));
  ASSERT_TRUE(out.grasp.wait_for(2, kFrameS)) << node.log();
  ASSERT_TRUE(out.pregrasp.wait_for(2, kFrameS));
  expect_joint_target(out.grasp.messages()[1], ref.plan["targets"]["grasp"], stamp2, "grasp (bgr8)");
  expect_joint_target(out.pregrasp.messages()[1], ref.plan["targets"]["pregrasp"], stamp2, "pregrasp (bgr8)");

  EXPECT_EQ(node.stop(), 0) << node.log();
  EXPECT_FALSE(node.stop_timed_out()) << "SIGINT did not stop the node";
}

// Unsupported encodings are refused with one log line naming topic and encoding (however many frames)
// and a status; an out-of-reach depth (16UC1, the scene 2.5 m farther) is published as the plan's
// status, never as a joint target.
TEST(RosNode, UnsupportedEncodingAndOutOfReachDepthAreStatusesOnly) {
  GRASP_SHARED_FILE(rgb_file, std::string("data/cornell/01/") + kOkSample + "r.png");
  GRASP_SHARED_FILE(depth_file, std::string("data/cornell/01/") + kOkSample + "d.tiff");
  GRASP_SHARED_FILE(weights, "weights/ginnet_authors_epoch06.safetensors");
  Scratch s("rosnode_status");
  const cv::Mat rgb = read_rgb(rgb_file);
  const cv::Mat depth = cv::imread(depth_file.string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(depth.type(), CV_32FC1);
  // The same scene 2.5 m farther away, in millimetres (16UC1): a point about 2.4 m below the arm's base.
  cv::Mat far_mm;
  cv::Mat(depth + 2.5f).convertTo(far_mm, CV_16UC1, 1000.0);
  const fs::path far_png = s.dir / "far.png";
  ASSERT_TRUE(cv::imwrite(far_png.string(), far_mm));
  const fs::path mm_camera = repo("configs/cameras/realsense_d435_640x480.yaml");  // depth_scale 0.001
  const Reference ref = reference_plan(s, weights, rgb_file, far_png, mm_camera, "far");
  const std::string want = ref.plan["status"];
  ASSERT_NE(want, "ok") << ref.plan.dump();

  RosSession& ros_session = session();
  ros::NodeHandle nh;
  const std::string ns = "status";
  Outs out(nh, ns);
  Ins in(nh, ns, false);
  NodeProcess node(ros_session, s.dir, ns,
                   {"--checkpoint", weights.string(), "--crop", "center", "--robot", repo("configs/robots/baxter_left.yaml").string(),
                    "--camera", mm_camera.string(), "--command", "grasp"});
  wait_up(node, [&] { return in.connected() && out.connected(true); });

  // Three frames with a grey colour image, then three with 64-bit float depth.
  cv::Mat grey;
  cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
  cv::Mat depth64;
  depth.convertTo(depth64, CV_64FC1);
  for (int i = 0; i < 3; ++i) {
    const ros::Time t(1700000100 + i, 0);
    in.send(image_message(grey, "mono8", t), image_message(depth, "32FC1", t));
  }
  ASSERT_TRUE(out.status.wait_for(1, kFrameS)) << node.log();
  for (int i = 0; i < 3; ++i) {
    const ros::Time t(1700000200 + i, 0);
    in.send(image_message(rgb, "rgb8", t), image_message(depth64, "64FC1", t));
  }
  const auto has = [&](const std::string& what) {
    for (const auto& m : out.status.messages())
      if (m.data.find(what) != std::string::npos) return true;
    return false;
  };
  ASSERT_TRUE(wait_until([&] { return has("'64FC1'"); }, kFrameS)) << node.log();
  EXPECT_TRUE(has("unsupported_encoding: /status/camera/color/image_raw: colour encoding 'mono8'"));
  EXPECT_TRUE(has("unsupported_encoding: /status/camera/aligned_depth_to_color/image_raw: depth encoding '64FC1'"));
  for (const auto& m : out.status.messages()) EXPECT_EQ(m.data.rfind("unsupported_encoding: ", 0), 0u) << m.data;

  // The far scene in millimetres.
  const size_t before = out.status.count();
  const ros::Time far_stamp(1700000300, 0);
  in.send(image_message(rgb, "rgb8", far_stamp), image_message(far_mm, "16UC1", far_stamp));
  ASSERT_TRUE(out.status.wait_for(before + 1, kFrameS)) << node.log();
  const std::string line = out.status.messages()[before].data;
  EXPECT_EQ(line.rfind(want + ": ", 0), 0u) << line << "\nwant status " << want;
  // The reason up to the IK's own account (iterations and restarts within a time budget vary run to run).
  const std::string reason = ref.plan["reason"].get<std::string>();
  const std::string fixed_part = reason.substr(0, reason.find(": best position error"));
  EXPECT_GT(fixed_part.size(), 20u) << reason;
  EXPECT_NE(line.find(": " + fixed_part), std::string::npos) << line << "\n" << reason;
  EXPECT_NE(line.find("stamp 1700000300.000000000"), std::string::npos) << line;
  std::this_thread::sleep_for(std::chrono::duration<double>(kQuietS));
  EXPECT_EQ(out.pose.count(), 0u);
  EXPECT_EQ(out.pregrasp.count(), 0u);
  EXPECT_EQ(out.grasp.count(), 0u);
  EXPECT_EQ(out.command.count(), 0u);

  EXPECT_EQ(node.stop(), 0) << node.log();
  // One log line per topic and encoding, not one per frame.
  const std::string log = node.log();
  const auto lines_with = [&](const std::string& what) {
    std::istringstream in_log(log);
    int n = 0;
    for (std::string l; std::getline(in_log, l);) n += l.find(what) != std::string::npos;
    return n;
  };
  EXPECT_EQ(lines_with("encoding 'mono8'"), 1) << log;
  EXPECT_EQ(lines_with("encoding '64FC1'"), 1) << log;
  EXPECT_EQ(lines_with(want + ": "), 1) << log;
}

// --on-trigger: frames alone plan nothing; each std_srvs/Trigger call plans the newest pair once and
// answers with the status; with no fresh pair the call fails after the timeout.
TEST(RosNode, OnTriggerPlansOncePerCall) {
  GRASP_SHARED_FILE(rgb_file, std::string("data/cornell/01/") + kOkSample + "r.png");
  GRASP_SHARED_FILE(depth_file, std::string("data/cornell/01/") + kOkSample + "d.tiff");
  GRASP_SHARED_FILE(weights, "weights/ginnet_authors_epoch06.safetensors");
  const fs::path camera = repo("configs/cameras/realsense_d435_640x480_metres.yaml");
  Scratch s("rosnode_trigger");
  const Reference ref = reference_plan(s, weights, rgb_file, depth_file, camera, "ok");
  ASSERT_EQ(ref.plan["status"], "ok") << ref.plan.dump();

  RosSession& ros_session = session();
  ros::NodeHandle nh;
  const std::string ns = "trigger";
  Outs out(nh, ns);
  Ins in(nh, ns, false);
  NodeProcess node(ros_session, s.dir, ns,
                   {"--checkpoint", weights.string(), "--crop", "center", "--robot", repo("configs/robots/baxter_left.yaml").string(),
                    "--camera", camera.string(), "--on-trigger", "--trigger-timeout-s", "2", "--command", "pregrasp"});
  wait_up(node, [&] { return in.connected() && out.connected(true); });
  const std::string service = "/" + ns + "/grasp/plan";
  ASSERT_TRUE(ros::service::waitForService(service, ros::Duration(kNodeStartS))) << node.log();

  const cv::Mat rgb = read_rgb(rgb_file);
  const cv::Mat depth = cv::imread(depth_file.string(), cv::IMREAD_UNCHANGED);
  const sensor_msgs::Image c = image_message(rgb, "rgb8", ros::Time(0)), d = image_message(depth, "32FC1", ros::Time(0));
  // A camera at 5 Hz.
  std::atomic<bool> streaming{true};
  std::atomic<int> sent{0};
  std::thread camera_thread([&] {
    while (streaming) {
      sensor_msgs::Image ci = c, di = d;
      ci.header.stamp = di.header.stamp = ros::Time(1700000400 + sent.load(), 0);
      in.send(ci, di);
      ++sent;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  });
  const auto call = [&](std_srvs::Trigger& srv) {
    auto f = std::async(std::launch::async, [&] { return ros::service::call(service, srv); });
    const bool answered = f.wait_for(std::chrono::duration<double>(kFrameS)) == std::future_status::ready;
    EXPECT_TRUE(answered) << "the trigger call did not return within " << kFrameS << " s";
    if (!answered) node.stop(5);  // unblocks the call
    return f.get();
  };

  ASSERT_TRUE(wait_until([&] { return sent >= 5; }, kFrameS));
  std::this_thread::sleep_for(std::chrono::duration<double>(kQuietS));
  EXPECT_EQ(out.status.count(), 0u) << "planned without a trigger";
  EXPECT_EQ(out.grasp.count(), 0u);

  for (size_t k = 1; k <= 2; ++k) {
    std_srvs::Trigger srv;
    ASSERT_TRUE(call(srv)) << node.log();
    EXPECT_TRUE(srv.response.success) << srv.response.message;
    EXPECT_EQ(srv.response.message.rfind("ok: ", 0), 0u) << srv.response.message;
    ASSERT_TRUE(out.grasp.wait_for(k, kFrameS) && out.pregrasp.wait_for(k, kFrameS) && out.command.wait_for(k, kFrameS))
        << node.log();
    const sensor_msgs::JointState g = out.grasp.messages()[k - 1];
    expect_joint_target(g, ref.plan["targets"]["grasp"], g.header.stamp, "grasp");
    expect_joint_target(out.pregrasp.messages()[k - 1], ref.plan["targets"]["pregrasp"], g.header.stamp, "pregrasp");
    const baxter_core_msgs::JointCommand cmd = out.command.messages()[k - 1];
    for (size_t i = 0; i < cmd.names.size(); ++i)
      EXPECT_NEAR(cmd.command[i], ref.plan["targets"]["pregrasp"]["joints"][cmd.names[i]].get<double>(), 1e-9);
    // Once per call: nothing more while frames keep coming.
    std::this_thread::sleep_for(std::chrono::duration<double>(kQuietS));
    EXPECT_EQ(out.grasp.count(), k);
    EXPECT_EQ(out.status.count(), k);
  }

  // No fresh pair: the call waits --trigger-timeout-s and fails with no_frame.
  streaming = false;
  camera_thread.join();
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));  // older than --trigger-max-age-s (0.5)
  std_srvs::Trigger srv;
  const auto asked = SteadyClock::now();
  ASSERT_TRUE(call(srv)) << node.log();
  EXPECT_FALSE(srv.response.success);
  EXPECT_EQ(srv.response.message.rfind("no_frame: ", 0), 0u) << srv.response.message;
  EXPECT_GE(std::chrono::duration<double>(SteadyClock::now() - asked).count(), 1.9);
  EXPECT_EQ(out.grasp.count(), 2u);

  EXPECT_EQ(node.stop(), 0) << node.log();
}

// --rate HZ: frames at 10 Hz, plans at most HZ a second (the newest pair each time).
TEST(RosNode, RateCapsThePlansPerSecond) {
  GRASP_SHARED_FILE(rgb_file, std::string("data/cornell/01/") + kOkSample + "r.png");
  GRASP_SHARED_FILE(depth_file, std::string("data/cornell/01/") + kOkSample + "d.tiff");
  GRASP_SHARED_FILE(weights, "weights/ginnet_authors_epoch06.safetensors");
  Scratch s("rosnode_rate");
  RosSession& ros_session = session();
  ros::NodeHandle nh;
  const std::string ns = "rate";
  Outs out(nh, ns);
  Ins in(nh, ns, false);
  NodeProcess node(ros_session, s.dir, ns,
                   {"--checkpoint", weights.string(), "--crop", "center", "--robot", repo("configs/robots/baxter_left.yaml").string(),
                    "--camera", repo("configs/cameras/realsense_d435_640x480_metres.yaml").string(), "--rate", "2",
                    "--stale-after-s", "0"});  // only plan lines, none for the stream's end
  wait_up(node, [&] { return in.connected() && out.connected(false); });
  const cv::Mat rgb = read_rgb(rgb_file);
  const cv::Mat depth = cv::imread(depth_file.string(), cv::IMREAD_UNCHANGED);
  sensor_msgs::Image c = image_message(rgb, "rgb8", ros::Time(0)), d = image_message(depth, "32FC1", ros::Time(0));
  const auto t0 = SteadyClock::now();
  int sent = 0;
  for (; sent < 30; ++sent) {
    c.header.stamp = d.header.stamp = ros::Time(1700000500, 0) + ros::Duration(0.1 * sent);
    in.send(c, d);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(out.status.wait_for(1, kFrameS)) << node.log();
  std::this_thread::sleep_for(std::chrono::milliseconds(700));  // a plan begun within the window
  // Plans start at least 0.5 s apart, none before t0: at most 2 x elapsed + 1 can have been answered.
  const double planned = double(out.status.count());
  const double elapsed_s = std::chrono::duration<double>(SteadyClock::now() - t0).count();
  EXPECT_GE(planned, 1);
  EXPECT_LE(planned, 2.0 * elapsed_s + 1) << "in " << elapsed_s << " s";
  EXPECT_LT(planned, sent);
  for (const auto& m : out.status.messages()) EXPECT_EQ(m.data.rfind("ok: ", 0), 0u) << m.data;
  EXPECT_EQ(node.stop(), 0) << node.log();
}

// No master yet: the node says it waits (bounded here by the test), and SIGINT stops it cleanly.
TEST(RosNode, WaitsForTheMasterAndStopsOnSigint) {
  GRASP_SHARED_FILE(weights, "weights/ginnet_authors_epoch06.safetensors");
  Scratch s("rosnode_nomaster");
  const int port = free_loopback_port();  // nothing listens there
  ChildProcess node({GRASP_BINARY, "ros-node", "--checkpoint", weights.string(), "--robot",
                     repo("configs/robots/baxter_left.yaml").string(), "--camera",
                     repo("configs/cameras/realsense_d435_640x480.yaml").string()},
                    {{"ROS_MASTER_URI", "http://127.0.0.1:" + std::to_string(port) + "/"}, {"ROS_IP", "127.0.0.1"},
                     {"ROS_HOME", s.dir.string()}},
                    s.dir / "out", s.dir / "err");
  EXPECT_TRUE(wait_until([&] { return slurp(s.dir / "err").find("waiting for the ROS master") != std::string::npos; },
                         kNodeStartS))
      << slurp(s.dir / "err");
  EXPECT_TRUE(node.running());
  EXPECT_EQ(node.stop(SIGINT, 20), 0) << slurp(s.dir / "err");
  EXPECT_FALSE(node.timed_out());
}

}  // namespace
