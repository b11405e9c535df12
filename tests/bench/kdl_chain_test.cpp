// The KDL chain grasp ik-bench compares with: built from the same robot YAML, its FK equals ours.
#include <gtest/gtest.h>

#include <filesystem>

#include <kdl/chainfksolverpos_recursive.hpp>
#include <random>

#include "bench/kdl_chain.h"
#include "robot/robot_model.h"

namespace grasp::bench {
namespace {

std::filesystem::path baxter_left_yaml() { return std::filesystem::path(GRASP_SOURCE_DIR) / "configs" / "robots" / "baxter_left.yaml"; }

TEST(KdlChain, FromTheSameYamlItsFkEqualsOurs) {
  const RobotModel model = RobotModel::load(baxter_left_yaml());
  for (const std::string frame : {"left_hand", "left_gripper"}) {
    const KDL::Chain chain = to_kdl_chain(model, frame);
    EXPECT_EQ(chain.getNrOfJoints(), 7u);
    KDL::ChainFkSolverPos_recursive fk(chain);
    std::mt19937_64 rng(11);
    for (int t = 0; t < 50; ++t) {
      JointVector q(7);
      for (int i = 0; i < 7; ++i)
        q[i] = std::uniform_real_distribution<double>(model.lower()[i], model.upper()[i])(rng);
      KDL::Frame F;
      ASSERT_GE(fk.JntToCart(to_kdl(q), F), 0);
      const Eigen::Isometry3d ours = model.fk(q, frame), theirs = from_kdl(F);
      EXPECT_LT((ours.translation() - theirs.translation()).norm(), 1e-12);
      EXPECT_LT((ours.linear() - theirs.linear()).cwiseAbs().maxCoeff(), 1e-12);
    }
  }
}

}  // namespace
}  // namespace grasp::bench
