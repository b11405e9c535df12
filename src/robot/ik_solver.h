// Joint-limited inverse kinematics: damped least squares / Levenberg–Marquardt with random restarts.
#pragma once
#include <cstdint>
#include <random>
#include <string>

#include "robot/robot_model.h"
#include "robot/time_budget.h"

namespace grasp::robot {

struct IkOptions {
  double position_tolerance_m = 1e-5;       // success: |p_target - p| <= this
  double orientation_tolerance_rad = 1e-5;  // and the rotation angle between them <= this
  double time_budget_ms = 5.0;              // budget for one solve, restarts included
  BudgetClock budget_clock = BudgetClock::kThreadCpu;  // time descheduled does not count (see TimeBudget)
  int iterations_per_attempt = 60;          // an attempt that has not converged by then restarts
  int max_total_iterations = 100000;        // hard cap besides the time budget
  // Damping lambda = damping_per_cost·|e|² + damping_bias (|e|² in m² + rad²): strong far from the
  // target, vanishing near it (quadratic convergence at the end).
  double damping_per_cost = 0.02;
  double damping_bias = 1e-7;
  bool random_restarts = true;              // restart from uniform random joints within limits
  std::uint64_t random_seed = 1;            // restarts are deterministic given this seed
};

struct IkResult {
  bool success = false;
  JointVector q;                     // [dof] always within the joint limits (best found on failure)
  double position_error_m = 0;       // |p_target - p(q)|
  double orientation_error_rad = 0;  // angle of R_target·R(q)ᵀ
  int iterations = 0;                // LM iterations over all attempts
  int restarts = 0;                  // attempts after the first
  double time_ms = 0;                // wall-clock time of the solve
};

// One solver per thread (it keeps a random generator). The frame is fixed at construction.
class IkSolver {
 public:
  IkSolver(const RobotModel& model, const std::string& frame = "", IkOptions options = {});

  // Solves FK(q) = target (base frame) starting from `seed` ([dof], clamped into the limits).
  IkResult solve(const Eigen::Isometry3d& target, const JointVector& seed);

  const IkOptions& options() const { return options_; }
  void set_options(const IkOptions& options);
  const Kinematics& kinematics() const { return kin_; }

 private:
  // One LM descent from q (in place); returns true on convergence. `best` tracks the lowest error.
  bool descend(const Eigen::Isometry3d& target, JointVector& q, TimeBudget& budget, IkResult& best, int& total_iterations);
  JointVector random_joints();
  void clamp_into_limits(JointVector& q) const;

  Kinematics kin_;
  JointVector lower_, upper_;
  IkOptions options_;
  std::mt19937_64 rng_;
};

}  // namespace grasp::robot
