// Micro-benchmarks of the robot module: FK, FK + Jacobian, one IK solve (Baxter left arm YAML).
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <random>

#include "robot/ik_solver.h"
#include "robot/robot_model.h"

namespace {

using namespace grasp::robot;

const RobotModel& model() {
  // Run from the repository root, or point GRASP_ROBOT_YAML at a robot YAML.
  static const RobotModel m = RobotModel::load(std::getenv("GRASP_ROBOT_YAML") ? std::getenv("GRASP_ROBOT_YAML")
                                                                                 : "configs/robots/baxter_left.yaml");
  return m;
}

std::vector<JointVector> random_joints(int n) {
  std::mt19937_64 rng(1);
  std::vector<JointVector> out;
  for (int k = 0; k < n; ++k) {
    JointVector q(model().dof());
    for (int i = 0; i < q.size(); ++i)
      q[i] = std::uniform_real_distribution<double>(model().lower()[i], model().upper()[i])(rng);
    out.push_back(q);
  }
  return out;
}

void BM_Fk(benchmark::State& state) {
  const Kinematics kin(model());
  const auto qs = random_joints(256);
  size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(kin.fk(qs[i++ & 255]));
}
BENCHMARK(BM_Fk);

void BM_FkJacobian(benchmark::State& state) {
  const Kinematics kin(model());
  const auto qs = random_joints(256);
  Eigen::Isometry3d T;
  Jacobian J;
  size_t i = 0;
  for (auto _ : state) {
    kin.fk_jacobian(qs[i++ & 255], T, J);
    benchmark::DoNotOptimize(J.data());
  }
}
BENCHMARK(BM_FkJacobian);

void BM_IkRandomTarget(benchmark::State& state) {
  const Kinematics kin(model());
  std::vector<Eigen::Isometry3d> targets;
  for (const auto& q : random_joints(1024)) targets.push_back(kin.fk(q));
  IkSolver solver(model());
  const JointVector seed = model().mid_range();
  size_t i = 0, ok = 0, n = 0;
  for (auto _ : state) {
    const IkResult r = solver.solve(targets[i++ & 1023], seed);
    ok += r.success;
    ++n;
  }
  state.counters["success"] = n ? static_cast<double>(ok) / n : 0.0;
}
BENCHMARK(BM_IkRandomTarget)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
