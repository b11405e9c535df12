// Damped least squares with adaptive (Levenberg–Marquardt) damping, an active set for joints held at
// their limits, stall detection and random restarts, all inside a wall-clock budget.
#include "robot/ik_solver.h"

#include <cmath>

#include "common/check.h"
#include "robot/pose_math.h"

namespace grasp::robot {
namespace {

using Vector6 = Eigen::Matrix<double, 6, 1>;

// An iteration that does not reduce the squared error below kStallRatio times the previous one is a
// stall; kStallLimit stalls in a row end the attempt (a local minimum, often at a joint limit).
constexpr double kStallRatio = 0.95;
constexpr int kStallLimit = 5;

struct ErrorNorms {
  double position = 0, orientation = 0, cost = 0;  // cost = |e|² (m² + rad²)
};

ErrorNorms norms(const Vector6& e) {
  const double p2 = e.head<3>().squaredNorm(), o2 = e.tail<3>().squaredNorm();
  return {std::sqrt(p2), std::sqrt(o2), p2 + o2};
}

// Damped least-squares step over the free joints: dq = Jᵀ (J Jᵀ + lambda I)⁻¹ e, with the columns of
// frozen joints left out (their dq is 0). J is [6, n] column-major. Hand-rolled 6×6 Cholesky: this
// is the inner loop, and it is faster than the general routines at this size.
void dls_step(const Jacobian& J, const std::array<bool, kMaxDof>& frozen, double lambda, const Vector6& e,
              JointVector& dq) {
  const int n = static_cast<int>(J.cols());
  const double* Jd = J.data();
  double A[6][6];
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c <= r; ++c) A[r][c] = 0.0;
  for (int k = 0; k < n; ++k) {
    if (frozen[k]) continue;
    const double* col = Jd + 6 * k;
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c <= r; ++c) A[r][c] += col[r] * col[c];
  }
  double inv_diag[6];
  for (int j = 0; j < 6; ++j) {
    double d = A[j][j] + lambda;
    for (int k = 0; k < j; ++k) d -= A[j][k] * A[j][k];
    d = std::sqrt(std::max(d, 1e-300));
    A[j][j] = d;
    inv_diag[j] = 1.0 / d;
    for (int i = j + 1; i < 6; ++i) {
      double t = A[i][j];
      for (int k = 0; k < j; ++k) t -= A[i][k] * A[j][k];
      A[i][j] = t * inv_diag[j];
    }
  }
  double y[6];
  for (int i = 0; i < 6; ++i) {
    double t = e[i];
    for (int k = 0; k < i; ++k) t -= A[i][k] * y[k];
    y[i] = t * inv_diag[i];
  }
  for (int i = 5; i >= 0; --i) {
    double t = y[i];
    for (int k = i + 1; k < 6; ++k) t -= A[k][i] * y[k];
    y[i] = t * inv_diag[i];
  }
  dq.resize(n);
  for (int k = 0; k < n; ++k) {
    if (frozen[k]) {
      dq[k] = 0.0;
      continue;
    }
    const double* col = Jd + 6 * k;
    double s = 0.0;
    for (int r = 0; r < 6; ++r) s += col[r] * y[r];
    dq[k] = s;
  }
}

}  // namespace

IkSolver::IkSolver(const RobotModel& model, const std::string& frame, IkOptions options)
    : kin_(model, frame), lower_(model.lower()), upper_(model.upper()), rng_(options.random_seed) {
  set_options(options);
}

void IkSolver::set_options(const IkOptions& options) {
  GRASP_CHECK(options.position_tolerance_m > 0 && options.orientation_tolerance_rad > 0,
              "ik: expected positive tolerances, got ", options.position_tolerance_m, " m and ",
              options.orientation_tolerance_rad, " rad");
  GRASP_CHECK(options.time_budget_ms > 0, "ik: expected a positive time budget, got ", options.time_budget_ms, " ms");
  GRASP_CHECK(options.iterations_per_attempt > 0, "ik: expected iterations_per_attempt > 0, got ",
              options.iterations_per_attempt);
  options_ = options;
  rng_.seed(options.random_seed);
}

JointVector IkSolver::random_joints() {
  JointVector q(kin_.dof());
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int i = 0; i < kin_.dof(); ++i) q[i] = lower_[i] + unit(rng_) * (upper_[i] - lower_[i]);
  return q;
}

void IkSolver::clamp_into_limits(JointVector& q) const {
  for (int i = 0; i < kin_.dof(); ++i) {
    double v = q[i];
    if (!std::isfinite(v)) v = 0.5 * (lower_[i] + upper_[i]);
    // A revolute joint is periodic: an angle past a limit may be inside the range one turn away.
    if (v > upper_[i] && v - 2 * M_PI >= lower_[i]) v -= 2 * M_PI;
    if (v < lower_[i] && v + 2 * M_PI <= upper_[i]) v += 2 * M_PI;
    q[i] = std::min(std::max(v, lower_[i]), upper_[i]);
  }
}

bool IkSolver::descend(const Eigen::Isometry3d& target, JointVector& q, TimeBudget& budget, IkResult& best,
                       int& total_iterations) {
  const int n = kin_.dof();
  Eigen::Isometry3d pose;
  Jacobian J(6, n);
  JointVector dq(n);
  kin_.fk_jacobian(q, pose, J);
  Vector6 e = pose_error(target, pose);
  ErrorNorms err = norms(e);
  int stalled = 0;
  for (int it = 0;; ++it) {
    const bool converged =
        err.position <= options_.position_tolerance_m && err.orientation <= options_.orientation_tolerance_rad;
    if (converged || err.cost < best.position_error_m * best.position_error_m +
                                     best.orientation_error_rad * best.orientation_error_rad) {
      best.q = q;
      best.position_error_m = err.position;
      best.orientation_error_rad = err.orientation;
    }
    if (converged) return true;
    if (it >= options_.iterations_per_attempt || stalled >= kStallLimit) return false;  // restart
    if (total_iterations >= options_.max_total_iterations) return false;
    if ((total_iterations & 3) == 0 && budget.expired()) return false;
    ++total_iterations;

    // Levenberg–Marquardt damping that vanishes with the error (Sugihara's choice, small bias).
    const double lambda = options_.damping_per_cost * err.cost + options_.damping_bias;
    // Active set: a joint at a limit whose step points outward is frozen, and the step recomputed.
    std::array<bool, kMaxDof> frozen{};
    for (int pass = 0; pass < 3; ++pass) {
      dls_step(J, frozen, lambda, e, dq);
      bool changed = false;
      for (int i = 0; i < n; ++i) {
        if (frozen[i]) continue;
        if ((q[i] <= lower_[i] && dq[i] < 0) || (q[i] >= upper_[i] && dq[i] > 0)) frozen[i] = changed = true;
      }
      if (!changed) break;
    }
    q += dq;
    clamp_into_limits(q);
    kin_.fk_jacobian(q, pose, J);
    e = pose_error(target, pose);
    const ErrorNorms next = norms(e);
    stalled = next.cost > kStallRatio * err.cost ? stalled + 1 : 0;
    err = next;
  }
}

IkResult IkSolver::solve(const Eigen::Isometry3d& target, const JointVector& seed) {
  GRASP_CHECK(seed.size() == kin_.dof(), "ik: expected a seed of ", kin_.dof(), " joint values, got ", seed.size());
  TimeBudget budget(options_.time_budget_ms, options_.budget_clock);
  IkResult best;
  best.q = seed;
  clamp_into_limits(best.q);
  best.position_error_m = INFINITY;
  best.orientation_error_rad = INFINITY;
  JointVector q = best.q;
  int total = 0;
  for (int attempt = 0;; ++attempt) {
    if (descend(target, q, budget, best, total)) {
      best.success = true;
      break;
    }
    if (!options_.random_restarts || total >= options_.max_total_iterations || budget.expired()) break;
    q = random_joints();
    best.restarts = attempt + 1;
  }
  best.iterations = total;
  best.time_ms = budget.elapsed_ms();
  return best;
}

}  // namespace grasp::robot
