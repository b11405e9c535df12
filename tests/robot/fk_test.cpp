// FK of the Baxter left arm against the golden vectors of BAXTER.md §1.4, and Jacobian checks.
#include <gtest/gtest.h>

#include <random>

#include "robot/pose_math.h"
#include "robot/robot_model.h"
#include "test_paths.h"

namespace grasp::robot {
namespace {

struct Golden {
  std::array<double, 7> q;
  const char* frame;
  Eigen::Vector3d position;
  std::array<double, 4> quaternion_xyzw;
};

// BAXTER.md §1.4, computed from the v1.2.0 baxter.urdf (6 decimals).
const Golden kGolden[] = {
    {{0, 0, 0, 0, 0, 0, 0}, "left_hand", {0.797462, 0.992465, 0.320976}, {-0.270599, 0.653281, 0.270599, 0.653281}},
    {{0, 0, 0, 0, 0, 0, 0}, "left_gripper", {0.815139, 1.010142, 0.320976}, {-0.270599, 0.653281, 0.270599, 0.653281}},
    {{0, -0.55, 0, 0.75, 0, 1.26, 0}, "left_hand", {0.633928, 0.828931, 0.219351}, {-0.382097, 0.922462, 0.021189, 0.051155}},
    {{0, -0.55, 0, 0.75, 0, 1.26, 0}, "left_gripper", {0.635883, 0.830885, 0.194505}, {-0.382097, 0.922462, 0.021189, 0.051155}},
    {{0.3, -0.4, -0.5, 1.2, 0.6, 0.9, -1.0}, "left_hand", {0.551259, 0.759934, 0.019539}, {-0.674346, 0.738386, 0.001312, 0.006485}},
    {{0.3, -0.4, -0.5, 1.2, 0.6, 0.9, -1.0}, "left_gripper", {0.551454, 0.760202, -0.005459}, {-0.674346, 0.738386, 0.001312, 0.006485}},
};

JointVector joints(const std::array<double, 7>& a) { return Eigen::Map<const Eigen::Matrix<double, 7, 1>>(a.data()); }

TEST(BaxterFk, MatchesGoldenVectors) {
  const RobotModel model = RobotModel::load(testing::baxter_left_yaml());
  ASSERT_EQ(model.dof(), 7);
  for (const Golden& g : kGolden) {
    const Eigen::Isometry3d T = model.fk(joints(g.q), g.frame);
    const auto q = quaternion_xyzw(T.linear());
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(T.translation()[i], g.position[i], 1e-6) << g.frame << " position " << i;
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(q[i], g.quaternion_xyzw[i], 1e-6) << g.frame << " quaternion " << i;
  }
}

TEST(BaxterFk, DefaultFrameIsTheToolFrame) {
  const RobotModel model = RobotModel::load(testing::baxter_left_yaml());
  EXPECT_EQ(model.tool_frame(), "left_gripper");
  const JointVector q = model.neutral();
  EXPECT_TRUE(model.fk(q).isApprox(model.fk(q, "left_gripper"), 1e-15));
  EXPECT_FALSE(model.fk(q).isApprox(model.fk(q, "left_hand"), 1e-6));
}

TEST(BaxterFk, MatchesTheDhTable) {
  // BAXTER.md §1.4 standard DH table, frame 7 = left_hand; an independent formulation of the same arm.
  const RobotModel model = RobotModel::load(testing::baxter_left_yaml());
  const double d[7] = {0.27035, 0, 0.36442, 0, 0.37429, 0, 0.229525};
  const double a[7] = {0.069, 0, 0.069, 0, 0.010, 0, 0};
  const double alpha[7] = {-M_PI / 2, M_PI / 2, -M_PI / 2, M_PI / 2, -M_PI / 2, M_PI / 2, 0};
  Eigen::Isometry3d base = Eigen::Isometry3d::Identity();
  base.translate(Eigen::Vector3d(0.024645, 0.219645, 0.118588)).rotate(Eigen::AngleAxisd(0.7854, Eigen::Vector3d::UnitZ()));
  base.translate(Eigen::Vector3d(0.055695, 0, 0.011038));
  std::mt19937_64 rng(3);
  for (int t = 0; t < 200; ++t) {
    JointVector q(7);
    for (int i = 0; i < 7; ++i)
      q[i] = std::uniform_real_distribution<double>(model.lower()[i], model.upper()[i])(rng);
    Eigen::Isometry3d T = base;
    for (int i = 0; i < 7; ++i) {
      const double theta = q[i] + (i == 1 ? M_PI / 2 : 0.0);
      T.rotate(Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()))
          .translate(Eigen::Vector3d(a[i], 0, d[i]))
          .rotate(Eigen::AngleAxisd(alpha[i], Eigen::Vector3d::UnitX()));
    }
    const Eigen::Isometry3d ours = model.fk(q, "left_hand");
    EXPECT_LT((ours.translation() - T.translation()).norm(), 1e-9);
    EXPECT_LT((ours.linear() - T.linear()).cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST(BaxterFk, JacobianMatchesFiniteDifferences) {
  const RobotModel model = RobotModel::load(testing::baxter_left_yaml());
  const Kinematics kin(model);
  std::mt19937_64 rng(5);
  for (int t = 0; t < 20; ++t) {
    JointVector q(7);
    for (int i = 0; i < 7; ++i)
      q[i] = std::uniform_real_distribution<double>(model.lower()[i], model.upper()[i])(rng);
    Eigen::Isometry3d T;
    Jacobian J;
    kin.fk_jacobian(q, T, J);
    EXPECT_TRUE(T.isApprox(kin.fk(q), 1e-14));
    const double h = 1e-6;
    for (int i = 0; i < 7; ++i) {
      JointVector qp = q, qm = q;
      qp[i] += h;
      qm[i] -= h;
      const Eigen::Isometry3d Tp = kin.fk(qp), Tm = kin.fk(qm);
      const Eigen::Vector3d v = (Tp.translation() - Tm.translation()) / (2 * h);
      const Eigen::Vector3d w = rotation_log(Tp.linear() * Tm.linear().transpose()) / (2 * h);
      EXPECT_LT((J.block<3, 1>(0, i) - v).norm(), 1e-7) << "joint " << i;
      EXPECT_LT((J.block<3, 1>(3, i) - w).norm(), 1e-7) << "joint " << i;
    }
  }
}

TEST(BaxterFk, RightArmIsTheMirroredMount) {
  const RobotModel left = RobotModel::load(testing::baxter_left_yaml());
  const RobotModel right = RobotModel::load(testing::baxter_right_yaml());
  EXPECT_EQ(right.joint_names().front(), "right_s0");
  EXPECT_EQ(right.tool_frame(), "right_gripper");
  // Mirroring the base about the XZ plane: the s0 joint origin of the right arm is the reflection.
  const Eigen::Vector3d l = (left.mount_transform() * left.joints()[0].origin).translation();
  const Eigen::Vector3d r = (right.mount_transform() * right.joints()[0].origin).translation();
  EXPECT_NEAR(r.x(), l.x(), 1e-12);
  EXPECT_NEAR(r.y(), -l.y(), 1e-12);
  EXPECT_NEAR(r.z(), l.z(), 1e-12);
  EXPECT_NEAR(l.x(), 0.064027, 1e-6);  // BAXTER.md: base -> s0 joint frame (0.064027, 0.259027, 0.129626)
  EXPECT_NEAR(l.y(), 0.259027, 1e-6);
  EXPECT_NEAR(l.z(), 0.129626, 1e-6);
}

}  // namespace
}  // namespace grasp::robot
