// grasp planning: the three top-down cases of BAXTER.md §1.4 seen by a synthetic camera, an
// unreachable one, invalid depth, the opening check, and a real Cornell depth image.
#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/imgproc.hpp>

#include "common/check.h"
#include "robot/camera.h"
#include "robot/grasp_plan.h"
#include "robot/pose_math.h"
#include "robot/robot_model.h"
#include "support/shared.h"
#include "test_paths.h"

namespace grasp::robot {
namespace {

// Looking straight down from (0.65, 0.35, 0.95): image right = −Y_base, image down = −X_base, so an
// image grasp angle a gives the closing axis (sin a, −cos a, 0), i.e. the yaw of the anchors.
Camera top_down_camera() {
  Camera c;
  c.name = "test_top_down";
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 615.0;
  c.cx = 320.0;
  c.cy = 240.0;
  c.depth_scale = 1.0;
  c.T_base_camera.linear() << 0, -1, 0, -1, 0, 0, 0, 0, -1;
  c.T_base_camera.translation() = Eigen::Vector3d(0.65, 0.35, 0.95);
  return c;
}

// Pixel and depth at which the camera sees the base point p.
Eigen::Vector3d pixel_of(const Camera& c, const Eigen::Vector3d& p) {
  const Eigen::Vector3d pc = c.T_base_camera.inverse() * p;
  return {c.fx * pc.x() / pc.z() + c.cx, c.fy * pc.y() / pc.z() + c.cy, pc.z()};
}

cv::Mat flat_depth(const Camera& c, double depth_m) { return cv::Mat(c.height, c.width, CV_32F, cv::Scalar(depth_m)); }

struct Anchor {
  Eigen::Vector3d p;
  double yaw;
};
// BAXTER.md §1.4 top-down targets.
const Anchor kAnchors[] = {{{0.65, 0.35, -0.10}, 0.0}, {{0.70, 0.20, -0.15}, M_PI / 4}, {{0.55, 0.55, 0.00}, -M_PI / 3}};

void expect_reaches(const RobotModel& model, const PlannedTarget& t) {
  ASSERT_TRUE(t.reachable);
  EXPECT_TRUE(model.within_limits(t.ik.q));
  const auto e = pose_error(t.pose, model.fk(t.ik.q));
  EXPECT_LE(e.head<3>().norm(), 1e-5);
  EXPECT_LE(e.tail<3>().norm(), 1e-5);
  EXPECT_GE(t.min_limit_margin_rad, 0.0);
}

TEST(GraspPlan, TopDownAnchorsOfBaxterMd) {
  const RobotModel model = RobotModel::load(testing::baxter_left_yaml());
  const Camera cam = top_down_camera();
  for (const Anchor& a : kAnchors) {
    const Eigen::Vector3d px = pixel_of(cam, a.p);
    const ImageGrasp g{px.x(), px.y(), a.yaw, 25.0};
    const PlanResult r = plan_grasp(model, cam, flat_depth(cam, px.z()), g);
    ASSERT_TRUE(r.ok()) << r.reason;
    EXPECT_NEAR(r.depth_m, px.z(), 1e-6);
    EXPECT_LT((r.target_pose.translation() - a.p).norm(), 1e-6);
    const Eigen::Matrix3d R = r.target_pose.linear();
    EXPECT_LT((R.col(2) - Eigen::Vector3d(0, 0, -1)).norm(), 1e-9);  // approach straight down
    // Closing axis (tool y) along the anchor's yaw, up to the symmetric flip.
    const Eigen::Vector3d y_expected(std::sin(a.yaw), -std::cos(a.yaw), 0.0);
    EXPECT_NEAR(std::abs(R.col(1).dot(y_expected)), 1.0, 1e-9);
    const double flip = std::remainder(r.chosen_angle_rad - a.yaw, M_PI);
    EXPECT_NEAR(flip, 0.0, 1e-12);
    expect_reaches(model, r.grasp);
    expect_reaches(model, r.pregrasp);
    EXPECT_LT((r.pregrasp.pose.translation() - (r.target_pose.translation() + Eigen::Vector3d(0, 0, 0.10))).norm(), 1e-12);
    EXPECT_LT((r.pregrasp.pose.linear() - R).norm(), 1e-12);
    // 25 px at depth d: 25·d/fx metres; opening = width + clearance.
    EXPECT_NEAR(r.object_width_m, 25.0 * r.depth_m / cam.fx, 1e-12);
    EXPECT_NEAR(r.gripper_opening_m, r.object_width_m + 0.01, 1e-9);
  }
}

TEST(GraspPlan, AngleAndAnglePlusPiPlanTheSameGrasp) {
  const RobotModel model = RobotModel::load(testing::baxter_left_yaml());
  const Camera cam = top_down_camera();
  const Anchor& a = kAnchors[1];
  const Eigen::Vector3d px = pixel_of(cam, a.p);
  const PlanResult r1 = plan_grasp(model, cam, flat_depth(cam, px.z()), {px.x(), px.y(), a.yaw, 30.0});
  const PlanResult r2 = plan_grasp(model, cam, flat_depth(cam, px.z()), {px.x(), px.y(), a.yaw + M_PI, 30.0});
  ASSERT_TRUE(r1.ok() && r2.ok());
  EXPECT_LT((r1.target_pose.linear() - r2.target_pose.linear()).norm(), 1e-9);
}

TEST(GraspPlan, ChosenFlipKeepsTheWristRollFartherFromItsLimits) {
  const RobotModel model = RobotModel::load(testing::baxter_left_yaml());
  const Camera cam = top_down_camera();
  const auto w2_margin = [&](const JointVector& q) { return std::min(q[6] - model.lower()[6], model.upper()[6] - q[6]); };
  int compared = 0;  // anchors where both flips solve, so the margins are compared
  for (const Anchor& a : kAnchors) {
    const Eigen::Vector3d px = pixel_of(cam, a.p);
    const PlanResult r = plan_grasp(model, cam, flat_depth(cam, px.z()), {px.x(), px.y(), a.yaw, 30.0});
    ASSERT_TRUE(r.ok());
    const double chosen = std::min(w2_margin(r.grasp.ik.q), w2_margin(r.pregrasp.ik.q));
    // The other flip, solved the same way (grasp from the seed, pre-grasp from the grasp).
    IkSolver solver(model);
    Eigen::Isometry3d other = r.target_pose;
    other.linear() = top_down_orientation(model, cam, r.chosen_angle_rad + M_PI);
    const IkResult alt = solver.solve(other, model.neutral());
    if (!alt.success) continue;  // then the chosen one is the only valid flip
    other.translation().z() += 0.10;
    const IkResult alt_pre = solver.solve(other, alt.q);
    if (!alt_pre.success) continue;
    ++compared;
    EXPECT_GE(chosen, std::min(w2_margin(alt.q), w2_margin(alt_pre.q)) - 1e-9);
    EXPECT_GT(chosen, 0.0);
  }
  EXPECT_GE(compared, 3) << "anchors with both flips solvable";
}

TEST(GraspPlan, UnreachableTargetIsReportedWithoutJoints) {
  const RobotModel model = RobotModel::load(testing::baxter_left_yaml());
  const Camera cam = top_down_camera();
  // 3 m below the camera: z = −2.05 in the base frame, far beyond the arm's reach.
  const PlanResult r = plan_grasp(model, cam, flat_depth(cam, 3.0), {320, 240, 0.3, 20.0});
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.status, PlanStatus::kGraspUnreachable);
  EXPECT_NE(r.reason.find("unreachable"), std::string::npos);
  EXPECT_FALSE(r.grasp.reachable);
  const auto j = to_json(r);
  EXPECT_FALSE(j["success"].get<bool>());
  EXPECT_TRUE(j["targets"]["grasp"]["joints"].is_null());
  EXPECT_TRUE(j["targets"]["pregrasp"]["joints"].is_null());
  EXPECT_FALSE(j["targets"]["grasp"]["reachable"].get<bool>());
  EXPECT_GT(j["targets"]["grasp"]["position_error_m"].get<double>(), 0.5);
}

TEST(GraspPlan, InvalidDepthIsReported) {
  const RobotModel model = RobotModel::load(testing::baxter_left_yaml());
  const Camera cam = top_down_camera();
  cv::Mat depth = flat_depth(cam, 1.0);
  cv::rectangle(depth, cv::Rect(300, 220, 41, 41), cv::Scalar(std::numeric_limits<double>::quiet_NaN()), cv::FILLED);
  const PlanResult r = plan_grasp(model, cam, depth, {320, 240, 0.0, 20.0});
  EXPECT_EQ(r.status, PlanStatus::kInvalidDepth);
  EXPECT_EQ(r.depth_valid_pixels, 0);
  const auto j = to_json(r);
  EXPECT_EQ(j["status"], "invalid_depth");
  EXPECT_TRUE(j["target_pose"].is_null());
  EXPECT_TRUE(j["targets"]["grasp"]["joints"].is_null());
}

TEST(GraspPlan, RobustDepthIgnoresHolesAndOutliers) {
  cv::Mat depth(50, 50, CV_32F, cv::Scalar(0.8));
  depth.at<float>(25, 25) = 0.0f;                                      // hole
  depth.at<float>(24, 25) = std::numeric_limits<float>::quiet_NaN();  // hole
  depth.at<float>(26, 25) = 9.0f;                                      // out of range
  depth.at<float>(25, 26) = 0.5f;                                      // one outlier: the median ignores it
  PlanOptions opt;
  opt.depth_window_radius_px = 2;
  int valid = 0;
  EXPECT_NEAR(robust_depth(depth, 1.0, 25, 25, opt, &valid), 0.8, 1e-7);
  EXPECT_EQ(valid, 25 - 3);
  cv::Mat mm(50, 50, CV_16U, cv::Scalar(650));  // z16 millimetres
  EXPECT_NEAR(robust_depth(mm, 0.001, 10, 10, opt, &valid), 0.65, 1e-12);
}

TEST(GraspPlan, OpeningOutsideTheGripperRange) {
  const RobotModel model = RobotModel::load(testing::baxter_left_yaml());
  const Camera cam = top_down_camera();
  const Eigen::Vector3d px = pixel_of(cam, kAnchors[0].p);
  // 100 px at ~1.05 m ≈ 0.17 m: wider than the 0.058 m maximum.
  const PlanResult r = plan_grasp(model, cam, flat_depth(cam, px.z()), {px.x(), px.y(), 0.0, 100.0});
  EXPECT_EQ(r.status, PlanStatus::kOpeningOutOfRange);
  EXPECT_NE(r.reason.find("opening"), std::string::npos);
  EXPECT_LE(r.gripper_opening_m, model.gripper().max_opening_m);
}

TEST(GraspPlan, MalformedInputThrows) {
  const RobotModel model = RobotModel::load(testing::baxter_left_yaml());
  const Camera cam = top_down_camera();
  EXPECT_THROW(plan_grasp(model, cam, cv::Mat(100, 100, CV_32F, cv::Scalar(1.0)), {50, 50, 0, 10}), grasp::Error);
  EXPECT_THROW(plan_grasp(model, cam, flat_depth(cam, 1.0), {700, 50, 0, 10}), grasp::Error);
  EXPECT_THROW(plan_grasp(model, cam, flat_depth(cam, 1.0), {300, 50, 0, -1}), grasp::Error);
}

TEST(GraspPlan, JsonHasTheIssueKeysInSdkOrder) {
  const RobotModel model = RobotModel::load(testing::baxter_left_yaml());
  const Camera cam = top_down_camera();
  const Eigen::Vector3d px = pixel_of(cam, kAnchors[0].p);
  const auto j = to_json(plan_grasp(model, cam, flat_depth(cam, px.z()), {px.x(), px.y(), 0.0, 30.0}));
  for (const char* k : {"image_grasp", "target_pose", "gripper_opening_m", "targets"}) EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["target_pose"]["position"].size(), 3u);
  EXPECT_EQ(j["target_pose"]["quaternion_xyzw"].size(), 4u);
  for (const char* t : {"pregrasp", "grasp"}) {
    const auto& tj = j["targets"][t];
    EXPECT_TRUE(tj["reachable"].get<bool>());
    for (const char* k : {"position_error_m", "orientation_error_rad", "min_limit_margin_rad"}) EXPECT_TRUE(tj.contains(k));
    std::vector<std::string> keys;
    for (auto it = tj["joints"].begin(); it != tj["joints"].end(); ++it) keys.push_back(it.key());
    EXPECT_EQ(keys, (std::vector<std::string>{"left_s0", "left_s1", "left_e0", "left_e1", "left_w0", "left_w1", "left_w2"}));
  }
}

TEST(GraspPlan, CornellDepthImage) {
  GRASP_SHARED_FILE(depth_path, "data/cornell/01/pcd0100d.tiff");
  const RobotModel model = RobotModel::load(testing::baxter_left_yaml());
  const Camera cam = Camera::load(testing::config_path("configs/cameras/realsense_d435_640x480_metres.yaml"));
  const cv::Mat depth = read_depth_image(depth_path.string());
  ASSERT_EQ(depth.type(), CV_32F);
  const ImageGrasp g{320.0, 240.0, 0.5, 25.0};
  const PlanResult r = plan_grasp(model, cam, depth, g);
  ASSERT_GT(r.depth_valid_pixels, 100);
  // Independent check of the back-projection: centre pixel on the optical axis, depth = median.
  const Eigen::Vector3d expected = cam.T_base_camera * Eigen::Vector3d(0, 0, r.depth_m);
  EXPECT_LT((r.base_point - expected).norm(), 1e-9);
  EXPECT_GT(r.depth_m, 0.3);
  EXPECT_LT(r.depth_m, 2.0);
  // The table under the camera is about 1.1 m away, so the target is (0.65, 0.35, 0.95 − d), a few
  // cm below the first BAXTER.md top-down anchor (0.65, 0.35, −0.10): reachable straight down. The
  // 25 px opening is 25 d / fx ≈ 0.046 m, inside the gripper's range: the whole plan succeeds.
  EXPECT_LT(std::abs(cam.T_base_camera.translation().z() - r.depth_m - (-0.10)), 0.15) << r.depth_m;
  EXPECT_NEAR(r.object_width_m, 25.0 * r.depth_m / cam.fx, 1e-12);
  EXPECT_LT(r.object_width_m + 0.01, model.gripper().max_opening_m);
  ASSERT_TRUE(r.ok()) << r.reason;
  EXPECT_EQ(r.status, PlanStatus::kOk);
  expect_reaches(model, r.grasp);
  expect_reaches(model, r.pregrasp);
}

}  // namespace
}  // namespace grasp::robot
