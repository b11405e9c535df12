// IK property tests: every returned solution reaches its target within tolerance and within limits.
#include <gtest/gtest.h>

#include <chrono>
#include <limits>
#include <random>
#include <string>

#include "common/check.h"
#include "robot/ik_solver.h"
#include "robot/pose_math.h"
#include "robot/robot_model.h"
#include "test_paths.h"

namespace grasp::robot {
namespace {

JointVector random_within_limits(const RobotModel& m, std::mt19937_64& rng) {
  JointVector q(m.dof());
  for (int i = 0; i < m.dof(); ++i) q[i] = std::uniform_real_distribution<double>(m.lower()[i], m.upper()[i])(rng);
  return q;
}

// A top-down tool pose (tool z = −Z_base) at p with its x axis at `yaw`: Rz(yaw)·Rx(pi).
Eigen::Isometry3d top_down(const Eigen::Vector3d& p, double yaw) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = p;
  return T;
}

TEST(BaxterIk, EverySolutionReachesItsTargetWithinLimits) {
  const RobotModel model = RobotModel::load(testing::baxter_left_yaml());
  IkOptions opt;
  opt.time_budget_ms = 50.0;  // generous: this test is about correctness, not speed
  IkSolver solver(model, "", opt);
  const Kinematics kin(model);
  std::mt19937_64 rng(2024);
  int successes = 0;
  const int n = 400;
  for (int t = 0; t < n; ++t) {
    const Eigen::Isometry3d target = kin.fk(random_within_limits(model, rng));
    const IkResult r = solver.solve(target, model.mid_range());
    ASSERT_EQ(r.q.size(), 7);
    EXPECT_TRUE(model.within_limits(r.q)) << "target " << t;  // also on failure
    if (!r.success) continue;
    ++successes;
    const auto e = pose_error(target, kin.fk(r.q));
    EXPECT_LE(e.head<3>().norm(), opt.position_tolerance_m) << "target " << t;
    EXPECT_LE(e.tail<3>().norm(), opt.orientation_tolerance_rad) << "target " << t;
    EXPECT_NEAR(r.position_error_m, e.head<3>().norm(), 1e-12);
    EXPECT_NEAR(r.orientation_error_rad, e.tail<3>().norm(), 1e-12);
    // The mid-range seed is not the target's joints, so the solver iterated, and no attempt ran
    // past its iteration limit.
    EXPECT_GT(r.iterations, 0) << "target " << t;
    EXPECT_LE(r.iterations, (r.restarts + 1) * opt.iterations_per_attempt) << "target " << t;
    EXPECT_GT(r.time_ms, 0.0) << "target " << t;
  }
  // Every target is reachable by construction; a handful of failures would mean a broken solver.
  EXPECT_GE(successes, n - 2);
}

TEST(BaxterIk, SolvesTheTopDownAnchorsOfBaxterMd) {
  // BAXTER.md §1.4: three top-down targets for left_gripper, seeded from neutral.
  const RobotModel model = RobotModel::load(testing::baxter_left_yaml());
  IkSolver solver(model);
  const Kinematics kin(model);
  const std::pair<Eigen::Vector3d, double> anchors[] = {
      {{0.65, 0.35, -0.10}, 0.0}, {{0.70, 0.20, -0.15}, M_PI / 4}, {{0.55, 0.55, 0.00}, -M_PI / 3}};
  for (const auto& [p, yaw] : anchors) {
    const IkResult r = solver.solve(top_down(p, yaw), model.neutral());
    ASSERT_TRUE(r.success) << p.transpose();
    EXPECT_TRUE(model.within_limits(r.q));
    const Eigen::Isometry3d T = kin.fk(r.q);
    EXPECT_LT((T.translation() - p).norm(), 1e-5);
    EXPECT_LT((T.linear().col(2) - Eigen::Vector3d(0, 0, -1)).norm(), 1e-5);
  }
}

TEST(BaxterIk, AnchorJointVectorsAreTopDownAtTheirPositions) {
  // The joint vectors BAXTER.md lists (4 decimals) give those poses: checks the yaw convention used above.
  const RobotModel model = RobotModel::load(testing::baxter_left_yaml());
  const double qs[3][7] = {{-0.8789, -0.3885, 0.3474, 1.5204, -0.6412, 0.5547, -2.5334},
                           {-0.6128, -0.1802, -0.3913, 1.2617, -2.4437, -0.6235, -1.2844},
                           {-0.3104, -0.7069, 0.0873, 1.7639, -0.1339, 0.5196, -1.4463}};
  const Eigen::Isometry3d targets[3] = {top_down({0.65, 0.35, -0.10}, 0.0), top_down({0.70, 0.20, -0.15}, M_PI / 4),
                                        top_down({0.55, 0.55, 0.00}, -M_PI / 3)};
  for (int k = 0; k < 3; ++k) {
    const JointVector q = Eigen::Map<const Eigen::Matrix<double, 7, 1>>(qs[k]);
    const auto e = pose_error(targets[k], model.fk(q));
    EXPECT_LT(e.head<3>().norm(), 1e-3) << k;
    EXPECT_LT(e.tail<3>().norm(), 1e-3) << k;
  }
}

TEST(BaxterIk, UnreachableTargetFailsWithinLimitsAndReportsTheError) {
  const RobotModel model = RobotModel::load(testing::baxter_left_yaml());
  IkOptions opt;
  opt.time_budget_ms = 2.0;
  IkSolver solver(model, "", opt);
  const IkResult r = solver.solve(top_down({2.0, 0.3, 0.0}, 0.0), model.neutral());  // 2 m away: beyond reach
  EXPECT_FALSE(r.success);
  EXPECT_TRUE(model.within_limits(r.q));
  EXPECT_GT(r.position_error_m, 0.5);
  EXPECT_GT(r.restarts, 0);
}

// Milliseconds since t0 on the wall clock and on this thread's CPU clock.
struct Stopwatch {
  std::chrono::steady_clock::time_point wall0 = std::chrono::steady_clock::now();
  double cpu0 = thread_cpu_ms();
  double wall_ms() const {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - wall0).count();
  }
  double cpu_ms() const { return thread_cpu_ms() - cpu0; }
};

// On a target out of reach only the budget ends the solve (restarts go on until it is spent; the
// iteration cap is lifted): it fails with its best error, runs to the budget and stops soon after.
// Bounds: at least the budget, at most the budget + 0.5 s (a loaded machine; one LM step is µs).
TEST(BaxterIk, TimeBudgetEndsAnUnreachableSolveOnTime) {
  const RobotModel model = RobotModel::load(testing::baxter_left_yaml());
  const Eigen::Isometry3d target = top_down({2.0, 0.3, 0.0}, 0.0);  // 2 m away: beyond reach
  for (const BudgetClock clock : {BudgetClock::kWall, BudgetClock::kThreadCpu}) {
    for (const double budget_ms : {2.0, 40.0}) {
      IkOptions opt;
      opt.time_budget_ms = budget_ms;
      opt.budget_clock = clock;
      opt.max_total_iterations = std::numeric_limits<int>::max();
      IkSolver solver(model, "", opt);
      const Stopwatch watch;
      const IkResult r = solver.solve(target, model.neutral());
      const double wall_ms = watch.wall_ms(), cpu_ms = watch.cpu_ms();
      const std::string what = (clock == BudgetClock::kWall ? "wall " : "cpu ") + std::to_string(budget_ms) + " ms";
      EXPECT_FALSE(r.success) << what;
      EXPECT_GT(r.position_error_m, 0.5) << what;
      EXPECT_GT(r.restarts, 0) << what;
      EXPECT_LE(r.time_ms, wall_ms) << what;
      const double spent_ms = clock == BudgetClock::kWall ? r.time_ms : cpu_ms;  // what the budget counts
      EXPECT_GE(spent_ms, budget_ms) << what;
      EXPECT_LT(spent_ms, budget_ms + 500.0) << what;
      if (clock == BudgetClock::kWall) {
        EXPECT_LT(wall_ms, budget_ms + 500.0) << what;
      }
    }
  }
}

TEST(BaxterIk, SeedOutsideLimitsIsClampedAndWrongSizeThrows) {
  const RobotModel model = RobotModel::load(testing::baxter_left_yaml());
  IkSolver solver(model);
  const Eigen::Isometry3d target = model.fk(model.neutral());
  JointVector seed = model.neutral();
  seed[3] = 10.0;  // e1 far above its limit
  const IkResult r = solver.solve(target, seed);
  EXPECT_TRUE(r.success);
  EXPECT_TRUE(model.within_limits(r.q));
  EXPECT_THROW(solver.solve(target, JointVector::Zero(6)), grasp::Error);
}

TEST(BaxterIk, SeedAtTheSolutionConvergesImmediately) {
  const RobotModel model = RobotModel::load(testing::baxter_left_yaml());
  IkSolver solver(model);
  const JointVector q = model.neutral();
  const IkResult r = solver.solve(model.fk(q), q);
  EXPECT_TRUE(r.success);
  EXPECT_EQ(r.iterations, 0);
  EXPECT_LT((r.q - q).norm(), 1e-12);
}

TEST(BaxterIk, OtherFrameIsSolvedForThatFrame) {
  const RobotModel model = RobotModel::load(testing::baxter_left_yaml());
  IkSolver solver(model, "left_hand");
  JointVector q(7);
  q << 0.3, -0.4, -0.5, 1.2, 0.6, 0.9, -1.0;
  const Eigen::Isometry3d target = model.fk(q, "left_hand");
  const IkResult r = solver.solve(target, model.neutral());
  ASSERT_TRUE(r.success);
  EXPECT_LT((model.fk(r.q, "left_hand").translation() - target.translation()).norm(), 1e-5);
}

TEST(BaxterIk, RejectsBadOptions) {
  const RobotModel model = RobotModel::load(testing::baxter_left_yaml());
  IkOptions opt;
  opt.time_budget_ms = 0;
  EXPECT_THROW(IkSolver(model, "", opt), grasp::Error);
  opt = IkOptions{};
  opt.position_tolerance_m = -1;
  EXPECT_THROW(IkSolver(model, "", opt), grasp::Error);
  EXPECT_THROW(IkSolver(model, "no_such_frame"), grasp::Error);
}

}  // namespace
}  // namespace grasp::robot
