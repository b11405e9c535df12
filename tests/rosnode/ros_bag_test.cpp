// rosbag playback: a bag written here as `rosbag record` writes one (colour, depth, camera_info, and a
// latched /tf_static), played back to the node by librosbag's Player (the code behind `rosbag play`, in
// its own process: tests/tools/rosbag_play.cpp) at several rates: every frame is planned, and the same
// frame gives the same targets at every rate.
#include <gtest/gtest.h>

#include <map>
#include <string>

#include <tf2_msgs/TFMessage.h>

#include "rosnode/ros_test_helpers.h"
#include "support/child_process.h"

#if GRASP_TESTS_HAVE_ROSBAG
#include <rosbag/bag.h>
#endif

namespace {

using namespace grasp::testing;
using namespace grasp::testing::rosnode;

#if GRASP_TESTS_HAVE_ROSBAG

// The joint positions of every grasp target, by image stamp.
std::map<ros::Time, std::vector<double>> targets_by_stamp(Outs& out, size_t from) {
  std::map<ros::Time, std::vector<double>> by;
  const auto m = out.grasp.messages();
  for (size_t i = from; i < m.size(); ++i) by[m[i].header.stamp] = m[i].position;
  return by;
}

TEST(RosBag, PlaybackAtSeveralRatesGivesTheSameTargetsForTheSameFrames) {
  GRASP_ROS_FILES(f);
  Scratch s("rosbag_play");
  const auto [camera_yaml, cam, ref] = metres_scene(s, f);
  ASSERT_EQ(ref.plan["status"], "ok") << ref.plan.dump();

  // The bag: the scene seen by four camera frames 1 cm apart along the base x axis (four different
  // targets), one frame a second; the camera poses on /tf_static before the first frame.
  const std::string ns = "bag";
  const fs::path bag_file = s.dir / "frames.bag";
  constexpr int kFrames = 4;
  const ros::Time t0(1700020000, 0);
  {
    rosbag::Bag bag;
    bag.open(bag_file.string(), rosbag::bagmode::Write);
    tf2_msgs::TFMessage statics;
    for (int k = 0; k < kFrames; ++k) {
      Eigen::Isometry3d T = cam.T_base_camera;
      T.translation().x() += 0.01 * k;
      statics.transforms.push_back(transform_stamped(T, baxter().base_frame(), "bag_cam" + std::to_string(k), t0));
    }
    auto latched = boost::make_shared<ros::M_string>();
    (*latched)["callerid"] = "/recorder";
    (*latched)["latching"] = "1";
    (*latched)["topic"] = "/tf_static";
    (*latched)["type"] = ros::message_traits::datatype<tf2_msgs::TFMessage>();
    (*latched)["md5sum"] = ros::message_traits::md5sum<tf2_msgs::TFMessage>();
    (*latched)["message_definition"] = ros::message_traits::definition<tf2_msgs::TFMessage>();
    bag.write("/tf_static", t0 - ros::Duration(0.5), statics, latched);
    for (int k = 0; k < kFrames; ++k) {
      const ros::Time t = t0 + ros::Duration(1.0 * k);
      const std::string frame = "bag_cam" + std::to_string(k);
      bag.write("/" + ns + "/camera/color/camera_info", t, camera_info(cam, t, frame));
      bag.write("/" + ns + "/camera/color/image_raw", t + ros::Duration(0.001), image_message(f.rgb_img, "rgb8", t, frame));
      bag.write("/" + ns + "/camera/aligned_depth_to_color/image_raw", t + ros::Duration(0.002),
                image_message(f.depth_img, "32FC1", t, frame));
    }
    bag.close();
  }

  RosSession& rs = session();
  ros::NodeHandle nh;
  Outs out(nh, ns);
  NodeProcess node(rs, s.dir, ns, node_args(f, {"--stale-after-s", "0"}));
  wait_up(node, [&] { return out.connected(false); });

  std::map<double, std::map<ros::Time, std::vector<double>>> by_rate;
  for (const double rate : {1.0, 4.0}) {
    const size_t before = out.grasp.count(), statuses = out.status.count();
    const fs::path log = s.dir / ("play_" + std::to_string(int(rate)));
    ChildProcess play({GRASP_ROSBAG_PLAY, bag_file.string(), std::to_string(rate)}, rs.node_env(), log.string() + ".out",
                      log.string() + ".err");
    ASSERT_TRUE(wait_until([&] { return !play.running(); }, kNodeStartS)) << "rate " << rate << ": still playing";
    ASSERT_EQ(play.stop(), 0) << slurp(log.string() + ".err");
    ASSERT_TRUE(out.status.wait_for(statuses + kFrames, kFrameS))
        << "rate " << rate << ": " << out.status.count() - statuses << " of " << kFrames << " frames planned, grasps "
        << out.grasp.count() << " first " << (out.status.count() ? out.status.messages()[0].data : "") << "\n"
        << node.log();
    ASSERT_TRUE(out.grasp.wait_for(before + kFrames, kFrameS)) << "rate " << rate << "\n" << out.last_status();
    by_rate[rate] = targets_by_stamp(out, before);
    ASSERT_EQ(by_rate[rate].size(), size_t(kFrames)) << "rate " << rate;
  }
  // The first frame is `grasp plan`'s; the four frames differ; each frame the same at both rates.
  const auto& at1 = by_rate[1.0];
  ASSERT_TRUE(at1.count(t0));
  for (size_t j = 0; j < at1.at(t0).size(); ++j)
    EXPECT_NEAR(at1.at(t0)[j], ref.plan["targets"]["grasp"]["joints"][baxter().joint_names()[j]].get<double>(), 1e-6);
  EXPECT_NE(at1.at(t0), at1.at(t0 + ros::Duration(3.0))) << "frames 1 cm apart gave the same target";
  for (const auto& [stamp, q] : at1) EXPECT_EQ(by_rate[4.0].at(stamp), q) << "frame at " << stamp;
  EXPECT_EQ(node.stop(), 0) << node.log();
}

#else

TEST(RosBag, PlaybackAtSeveralRatesGivesTheSameTargetsForTheSameFrames) {
  if (shared_required()) FAIL() << "GRASP_REQUIRE_SHARED=1 but librosbag-dev was not found at configure time";
  GTEST_SKIP() << "librosbag-dev not found at configure time (scripts/setup.sh installs it): no bag playback test";
}

#endif

}  // namespace
