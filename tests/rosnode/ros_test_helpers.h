// Helpers of the tests/rosnode tests against a real master: the reference plan (`grasp predict` then
// `grasp plan` on the same files), the Cornell images as messages' pixels, the comparisons.
#pragma once
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <string>

#include <geometry_msgs/PoseStamped.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sensor_msgs/JointState.h>

#include "robot/robot_model.h"
#include "support/cli_run.h"
#include "support/ros_session.h"
#include "support/scratch.h"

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

}  // namespace grasp::testing::rosnode
