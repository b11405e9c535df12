// Eye-to-hand calibration recovers a known camera→base transform from synthetic pose pairs.
#include <gtest/gtest.h>

#include <random>

#include "common/check.h"
#include "robot/hand_eye.h"

namespace grasp::robot {
namespace {

Eigen::Isometry3d random_pose(std::mt19937_64& rng, double max_angle, const Eigen::Vector3d& centre, double spread) {
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Vector3d axis = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(max_angle * u(rng), axis).toRotationMatrix();
  T.translation() = centre + spread * Eigen::Vector3d(u(rng), u(rng), u(rng));
  return T;
}

TEST(HandEye, EyeToHandRecoversTheCameraPose) {
  std::mt19937_64 rng(9);
  Eigen::Isometry3d T_base_camera = Eigen::Isometry3d::Identity();
  T_base_camera.linear() << 0, -1, 0, -1, 0, 0, 0, 0, -1;
  T_base_camera.translation() = Eigen::Vector3d(0.65, 0.35, 0.95);
  const Eigen::Isometry3d T_gripper_target = random_pose(rng, 0.3, Eigen::Vector3d(0, 0, 0.05), 0.02);
  std::vector<Eigen::Isometry3d> base_gripper, camera_target;
  for (int i = 0; i < 12; ++i) {
    const Eigen::Isometry3d G = random_pose(rng, 0.8, Eigen::Vector3d(0.65, 0.35, 0.0), 0.15);
    base_gripper.push_back(G);
    camera_target.push_back(T_base_camera.inverse() * G * T_gripper_target);
  }
  // Not Tsai: its rotation parameter tan(angle/2) is singular at this 180° camera rotation.
  for (HandEyeMethod m : {HandEyeMethod::kPark, HandEyeMethod::kHoraud, HandEyeMethod::kAndreff, HandEyeMethod::kDaniilidis}) {
    const Eigen::Isometry3d X = calibrate_eye_to_hand(base_gripper, camera_target, m);
    EXPECT_LT((X.translation() - T_base_camera.translation()).norm(), 1e-6) << "method " << static_cast<int>(m);
    EXPECT_LT((X.linear() - T_base_camera.linear()).norm(), 1e-6);
  }
}

TEST(HandEye, NeedsMatchingAndEnoughPairs) {
  const std::vector<Eigen::Isometry3d> two(2, Eigen::Isometry3d::Identity()), three(3, Eigen::Isometry3d::Identity());
  EXPECT_THROW(calibrate_eye_to_hand(two, two), grasp::Error);
  EXPECT_THROW(calibrate_eye_to_hand(three, two), grasp::Error);
}

}  // namespace
}  // namespace grasp::robot
