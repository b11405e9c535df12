// IK benchmark in the TRAC-IK style: random joint vectors within limits, their FK poses as targets,
// seeds at mid-range; our solver and orocos-kdl's, interleaved per target in the same run.
#pragma once
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "robot/robot_model.h"
#include "robot/time_budget.h"

namespace grasp::bench {

struct IkBenchOptions {
  int n = 10000;                 // number of random targets
  std::uint64_t seed = 1;        // targets and random restarts
  double tolerance = 1e-5;       // metres and radians (both must hold)
  double time_budget_ms = 5.0;   // per solve; failed solves run to it
  std::string frame;             // "" = tool frame
  // How every solver's budget is counted (same for all); reported times are wall-clock either way.
  robot::BudgetClock clock = robot::BudgetClock::kThreadCpu;
};

struct IkSolverStats {
  std::string name;
  std::string description;
  int n = 0;
  int successes = 0;          // pose within tolerance AND joints within limits
  int pose_reached = 0;       // pose within tolerance, limits ignored
  double success_rate = 0;    // successes / n
  double mean_ms = 0, median_ms = 0, p99_ms = 0, max_ms = 0;  // over all solves, failures included
};

struct IkBenchReport {
  IkBenchOptions options;
  std::string robot;
  std::vector<IkSolverStats> solvers;  // ours first
};

// `progress(done)` is called every 500 targets (for a stderr line).
IkBenchReport run_ik_bench(const robot::RobotModel& model, const IkBenchOptions& options,
                           const std::function<void(int)>& progress = {});

// {"solvers": [{"name", "success_rate", "mean_ms", "median_ms", "p99_ms", ...}], "n": N, ...}
nlohmann::ordered_json to_json(const IkBenchReport& report);
// A Markdown table, one row per solver.
std::string to_table(const IkBenchReport& report);

}  // namespace grasp::bench
