// The ik-bench harness: our LM solver versus KDL NR_JL, LMA and LMA with random restarts.
#include "bench/ik_bench.h"

#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolverpos_lma.hpp>
#include <kdl/chainiksolverpos_nr_jl.hpp>
#include <kdl/chainiksolvervel_pinv.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>

#include "common/check.h"
#include "robot/ik_solver.h"
#include "bench/kdl_chain.h"
#include "robot/pose_math.h"

namespace grasp::bench {

using namespace grasp::robot;  // the solvers under test

namespace {

// The one success criterion applied to every solver's answer.
struct Verifier {
  const RobotModel& model;
  Kinematics kin;
  double tol;
  bool pose_ok(const Eigen::Isometry3d& target, const JointVector& q) const {
    const auto e = pose_error(target, kin.fk(q));
    return e.head<3>().norm() <= tol && e.tail<3>().norm() <= tol;
  }
};

// Maps each angle into [lower, upper] by whole turns when possible (revolute joints are periodic).
JointVector wrap_into_limits(const RobotModel& model, JointVector q) {
  for (int i = 0; i < q.size(); ++i) {
    const double lo = model.lower()[i], hi = model.upper()[i];
    if (!std::isfinite(q[i])) continue;
    const double turns = std::floor((q[i] - lo) / (2 * M_PI));
    const double v = q[i] - turns * 2 * M_PI;  // in [lo, lo + 2pi)
    if (v <= hi) q[i] = v;
  }
  return q;
}

struct Sample {
  bool success = false;
  bool pose_reached = false;
  double ms = 0;
};

class Candidate {
 public:
  virtual ~Candidate() = default;
  virtual Sample solve(const Eigen::Isometry3d& target, const JointVector& seed) = 0;
  std::string name, description;
};

class OursCandidate : public Candidate {
 public:
  OursCandidate(const RobotModel& m, const Verifier& v, const IkBenchOptions& o)
      : model_(m), verify_(v), solver_(m, o.frame, make_options(o)) {
    name = "grasp_lm";
    description = "ours: LM/DLS, active-set joint limits, random restarts";
  }
  Sample solve(const Eigen::Isometry3d& target, const JointVector& seed) override {
    const TimeBudget timer(1.0, BudgetClock::kWall);  // only its clock
    const IkResult r = solver_.solve(target, seed);
    Sample s;
    s.ms = timer.elapsed_ms();
    s.pose_reached = verify_.pose_ok(target, r.q);
    s.success = r.success && s.pose_reached && model_.within_limits(r.q);
    return s;
  }

 private:
  static IkOptions make_options(const IkBenchOptions& o) {
    IkOptions opt;
    opt.position_tolerance_m = o.tolerance;
    opt.orientation_tolerance_rad = o.tolerance;
    opt.time_budget_ms = o.time_budget_ms;
    opt.budget_clock = o.clock;
    opt.random_seed = o.seed + 1000;
    return opt;
  }
  const RobotModel& model_;
  const Verifier& verify_;
  IkSolver solver_;
};

// KDL Newton–Raphson with joint limits, one iteration per call in a timed loop (as TRAC-IK's benchmark).
class KdlNrJlCandidate : public Candidate {
 public:
  KdlNrJlCandidate(const RobotModel& m, const KDL::Chain& chain, const Verifier& v, const IkBenchOptions& o)
      : model_(m), verify_(v), budget_ms_(o.time_budget_ms), clock_(o.clock), fk_(chain), vel_(chain),
        // KDL compares each twist component with eps; tol/sqrt(3) makes that imply both norms <= tol.
        ik_(chain, to_kdl(m.lower()), to_kdl(m.upper()), fk_, vel_, 1, o.tolerance / std::sqrt(3.0)) {
    name = "kdl_nr_jl";
    description = "KDL ChainIkSolverPos_NR_JL (pinv), timed loop";
  }
  Sample solve(const Eigen::Isometry3d& target, const JointVector& seed) override {
    TimeBudget budget(budget_ms_, clock_);
    const KDL::Frame goal = to_kdl(target);
    KDL::JntArray q = to_kdl(seed), out(q.rows());
    int rc = -1;
    do {
      rc = ik_.CartToJnt(q, goal, out);
      q = out;
    } while (rc < 0 && !budget.expired());
    Sample s;
    s.ms = budget.elapsed_ms();
    const JointVector qj = from_kdl(q);
    s.pose_reached = verify_.pose_ok(target, qj);
    s.success = rc >= 0 && s.pose_reached && model_.within_limits(qj);
    return s;
  }

 private:
  const RobotModel& model_;
  const Verifier& verify_;
  double budget_ms_;
  BudgetClock clock_;
  KDL::ChainFkSolverPos_recursive fk_;
  KDL::ChainIkSolverVel_pinv vel_;
  KDL::ChainIkSolverPos_NR_JL ik_;
};

// KDL Levenberg–Marquardt (no joint limits); with restarts: random seeds until an in-limit answer.
class KdlLmaCandidate : public Candidate {
 public:
  KdlLmaCandidate(const RobotModel& m, const KDL::Chain& chain, const Verifier& v, const IkBenchOptions& o, bool restarts)
      : model_(m), verify_(v), budget_ms_(o.time_budget_ms), clock_(o.clock), restarts_(restarts), rng_(o.seed + 2000),
        ik_(chain, Eigen::Matrix<double, 6, 1>::Ones(), o.tolerance) {
    name = restarts ? "kdl_lma_rr" : "kdl_lma";
    description = restarts ? "KDL ChainIkSolverPos_LMA + random restarts, out-of-limit answers rejected"
                           : "KDL ChainIkSolverPos_LMA, one call, no joint limits";
  }
  Sample solve(const Eigen::Isometry3d& target, const JointVector& seed) override {
    TimeBudget budget(budget_ms_, clock_);
    const KDL::Frame goal = to_kdl(target);
    KDL::JntArray q = to_kdl(seed), out(q.rows());
    Sample s;
    for (;;) {
      const int rc = ik_.CartToJnt(q, goal, out);
      const JointVector qj = wrap_into_limits(model_, from_kdl(out));
      const bool reached = rc >= 0 && verify_.pose_ok(target, qj);
      s.pose_reached = s.pose_reached || reached;
      if (reached && model_.within_limits(qj)) {
        s.success = true;
        break;
      }
      if (!restarts_ || budget.expired()) break;
      std::uniform_real_distribution<double> unit(0.0, 1.0);
      for (int i = 0; i < model_.dof(); ++i)
        q(i) = model_.lower()[i] + unit(rng_) * (model_.upper()[i] - model_.lower()[i]);
    }
    s.ms = budget.elapsed_ms();
    return s;
  }

 private:
  const RobotModel& model_;
  const Verifier& verify_;
  double budget_ms_;
  BudgetClock clock_;
  bool restarts_;
  std::mt19937_64 rng_;
  KDL::ChainIkSolverPos_LMA ik_;
};

IkSolverStats summarise(const Candidate& c, std::vector<Sample>& samples) {
  IkSolverStats st;
  st.name = c.name;
  st.description = c.description;
  st.n = static_cast<int>(samples.size());
  std::vector<double> times;
  double sum = 0;
  for (const auto& s : samples) {
    st.successes += s.success;
    st.pose_reached += s.pose_reached;
    times.push_back(s.ms);
    sum += s.ms;
  }
  std::sort(times.begin(), times.end());
  const size_t n = times.size();
  st.success_rate = n ? static_cast<double>(st.successes) / n : 0;
  st.mean_ms = n ? sum / n : 0;
  st.median_ms = n ? (n % 2 ? times[n / 2] : 0.5 * (times[n / 2 - 1] + times[n / 2])) : 0;
  st.p99_ms = n ? times[std::min(n - 1, static_cast<size_t>(std::ceil(0.99 * n)) - 1)] : 0;
  st.max_ms = n ? times.back() : 0;
  return st;
}

}  // namespace

IkBenchReport run_ik_bench(const RobotModel& model, const IkBenchOptions& options, const std::function<void(int)>& progress) {
  GRASP_CHECK(options.n > 0, "ik-bench: expected n > 0, got ", options.n);
  GRASP_CHECK(options.tolerance > 0 && options.time_budget_ms > 0, "ik-bench: expected a positive tolerance and budget, got ",
              options.tolerance, " and ", options.time_budget_ms, " ms");
  const Kinematics kin(model, options.frame);
  const Verifier verify{model, kin, options.tolerance};
  const KDL::Chain chain = to_kdl_chain(model, options.frame);

  std::vector<std::unique_ptr<Candidate>> candidates;
  candidates.push_back(std::make_unique<OursCandidate>(model, verify, options));
  candidates.push_back(std::make_unique<KdlNrJlCandidate>(model, chain, verify, options));
  candidates.push_back(std::make_unique<KdlLmaCandidate>(model, chain, verify, options, false));
  candidates.push_back(std::make_unique<KdlLmaCandidate>(model, chain, verify, options, true));

  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const JointVector seed = model.mid_range();
  std::vector<std::vector<Sample>> samples(candidates.size());
  for (int t = 0; t < options.n; ++t) {
    JointVector q(model.dof());
    for (int i = 0; i < model.dof(); ++i) q[i] = model.lower()[i] + unit(rng) * (model.upper()[i] - model.lower()[i]);
    const Eigen::Isometry3d target = kin.fk(q);
    // Interleaved: machine load affects every solver alike.
    for (size_t c = 0; c < candidates.size(); ++c) samples[c].push_back(candidates[c]->solve(target, seed));
    if (progress && (t + 1) % 500 == 0) progress(t + 1);
  }
  IkBenchReport report;
  report.options = options;
  report.robot = model.name();
  for (size_t c = 0; c < candidates.size(); ++c) report.solvers.push_back(summarise(*candidates[c], samples[c]));
  return report;
}

nlohmann::ordered_json to_json(const IkBenchReport& report) {
  nlohmann::ordered_json solvers = nlohmann::ordered_json::array();
  for (const auto& s : report.solvers)
    solvers.push_back({{"name", s.name},
                       {"description", s.description},
                       {"success_rate", s.success_rate},
                       {"successes", s.successes},
                       {"pose_reached_rate", s.n ? static_cast<double>(s.pose_reached) / s.n : 0.0},
                       {"mean_ms", s.mean_ms},
                       {"median_ms", s.median_ms},
                       {"p99_ms", s.p99_ms},
                       {"max_ms", s.max_ms}});
  return {{"solvers", solvers},
          {"n", report.options.n},
          {"seed", report.options.seed},
          {"tolerance", report.options.tolerance},
          {"time_budget_ms", report.options.time_budget_ms},
          {"budget_clock", report.options.clock == BudgetClock::kWall ? "wall" : "thread_cpu"},
          {"robot", report.robot}};
}

std::string to_table(const IkBenchReport& report) {
  std::string out = "| solver | success (within limits) | pose reached (limits ignored) | mean ms | median ms | p99 ms |\n"
                    "|---|---|---|---|---|---|\n";
  char line[256];
  for (const auto& s : report.solvers) {
    std::snprintf(line, sizeof line, "| %s | %.2f %% (%d/%d) | %.2f %% | %.4f | %.4f | %.4f |\n", s.name.c_str(),
                  100.0 * s.success_rate, s.successes, s.n, s.n ? 100.0 * s.pose_reached / s.n : 0.0, s.mean_ms,
                  s.median_ms, s.p99_ms);
    out += line;
  }
  return out;
}

}  // namespace grasp::bench
