// The safety envelope on hand-made plans: each limit refuses with its word, inside passes.
#include <gtest/gtest.h>

#include "rosnode/safety_envelope.h"
#include "rosnode/ros_test_helpers.h"

namespace {

using namespace grasp;
using namespace grasp::testing::rosnode;

robot::PlanResult plan_at(const robot::JointVector& q, const Eigen::Vector3d& p) {
  robot::PlanResult r;
  r.status = robot::PlanStatus::kOk;
  for (robot::PlannedTarget* t : {&r.pregrasp, &r.grasp}) {
    t->reachable = t->solved = true;
    t->ik.q = q;
    t->pose.translation() = p;
  }
  r.pregrasp.pose.translation().z() += 0.1;
  return r;
}

TEST(SafetyEnvelope, EachLimitRefusesWithItsWord) {
  const robot::RobotModel& m = baxter();
  const robot::JointVector mid = m.mid_range();
  const robot::PlanResult inside = plan_at(mid, Eigen::Vector3d(0.6, 0.3, 0.0));
  rosnode::SafetyEnvelope e;
  e.box_min = Eigen::Vector3d(0.2, -1, -0.2);
  e.box_max = Eigen::Vector3d(1.0, 1, 0.5);
  EXPECT_FALSE(rosnode::check_envelope(e, m, inside, inside.grasp, std::nullopt));

  // A joint 0.01 rad inside its upper limit, with a margin of 0.02.
  robot::JointVector near = mid;
  near[2] = m.upper()[2] - 0.01;
  auto r = rosnode::check_envelope(e, m, plan_at(near, Eigen::Vector3d(0.6, 0.3, 0.0)), inside.grasp, std::nullopt);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->word, "joint_margin");
  EXPECT_NE(r->reason.find(m.joint_names()[2]), std::string::npos) << r->reason;

  // Below the box (z = -0.3).
  r = rosnode::check_envelope(e, m, plan_at(mid, Eigen::Vector3d(0.6, 0.3, -0.3)), inside.grasp, std::nullopt);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->word, "outside_workspace");

  // A step of 0.5 rad on one joint from the last command, with at most 0.3 allowed; 0.2 passes.
  e.max_joint_step_rad = 0.3;
  robot::JointVector last = mid;
  last[4] -= 0.5;
  r = rosnode::check_envelope(e, m, inside, inside.grasp, last);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->word, "joint_step");
  EXPECT_NE(r->reason.find(m.joint_names()[4]), std::string::npos) << r->reason;
  last[4] = mid[4] - 0.2;
  EXPECT_FALSE(rosnode::check_envelope(e, m, inside, inside.grasp, last));
  // No step limit without a last command (the first one).
  EXPECT_FALSE(rosnode::check_envelope(e, m, inside, inside.grasp, std::nullopt));
}

}  // namespace
