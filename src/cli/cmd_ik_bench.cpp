// `grasp ik-bench`: our IK against orocos-kdl's on random reachable targets (TRAC-IK's protocol).
#include <cstdio>
#include <fstream>
#include <memory>

#include "cli/command.h"
#include "common/check.h"
#include "bench/ik_bench.h"
#include "robot/robot_model.h"

namespace {

struct BenchArgs {
  std::string robot, json, clock = "cpu", frame;
  int n = 10000;
  std::uint64_t seed = 1;
  double budget_ms = 5.0, tolerance = 1e-5;
};

int run_bench(const BenchArgs& a) {
  using namespace grasp::robot;
  using namespace grasp::bench;
  const RobotModel model = RobotModel::load(a.robot);
  GRASP_CHECK(a.clock == "cpu" || a.clock == "wall", "--clock: expected cpu or wall, got '", a.clock, "'");
  IkBenchOptions o;
  o.n = a.n;
  o.seed = a.seed;
  o.time_budget_ms = a.budget_ms;
  o.tolerance = a.tolerance;
  o.frame = a.frame;
  o.clock = a.clock == "wall" ? BudgetClock::kWall : BudgetClock::kThreadCpu;
  std::fprintf(stderr, "ik-bench: %s, %d targets, seed %llu, tolerance %g, budget %g ms (%s clock)\n", model.name().c_str(),
               o.n, static_cast<unsigned long long>(o.seed), o.tolerance, o.time_budget_ms, a.clock.c_str());
  const IkBenchReport report =
      run_ik_bench(model, o, [&](int done) { std::fprintf(stderr, "ik-bench: %d / %d targets\n", done, o.n); });
  std::printf("%s", to_table(report).c_str());
  if (!a.json.empty()) {
    std::ofstream out(a.json);
    GRASP_RUNTIME_CHECK(out.good(), "--json: expected a writable file, got '", a.json, "'");
    out << to_json(report).dump(2) << "\n";
    GRASP_RUNTIME_CHECK(out.good(), "--json: failed writing '", a.json, "'");
  }
  return 0;
}

const bool registered = grasp::cli::register_command(
    {"ik-bench", "Benchmark our IK against KDL NR_JL / LMA / LMA+restarts on random reachable targets",
     [](CLI::App& sub) {
       auto a = std::make_shared<BenchArgs>();
       sub.add_option("--robot", a->robot, "Robot YAML")->required();
       sub.add_option("--n", a->n, "Number of random targets")->capture_default_str();
       sub.add_option("--seed", a->seed, "Random seed")->capture_default_str();
       sub.add_option("--json", a->json, "Write {\"solvers\": [...], \"n\": N} here");
       sub.add_option("--budget-ms", a->budget_ms, "Per-solve time budget (ms)")->capture_default_str();
       sub.add_option("--tolerance", a->tolerance, "Position (m) and orientation (rad) tolerance")->capture_default_str();
       sub.add_option("--clock", a->clock, "Budget clock for every solver: cpu (thread CPU time) or wall")->capture_default_str();
       sub.add_option("--frame", a->frame, "Frame (default: tool_frame)");
       return [a] { return run_bench(*a); };
     }});

}  // namespace
