// `grasp ik`: joint-limited IK of one base-frame pose with our LM solver.
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "cli/command.h"
#include "common/check.h"
#include "robot/ik_solver.h"
#include "robot/pose_math.h"
#include "robot/robot_model.h"
#include "robot/text_parse.h"

namespace {

struct IkArgs {
  std::string robot, pose, seed, frame;
  double budget_ms = 5.0, tolerance = 1e-5;
  bool json = false;
};

int run_ik(const IkArgs& a) {
  using namespace grasp::robot;
  const RobotModel model = RobotModel::load(a.robot);
  const std::vector<double> v = parse_number_list(a.pose, 7, "--pose");
  const Eigen::Isometry3d target = pose_from_xyz_quat({v[0], v[1], v[2]}, {v[3], v[4], v[5], v[6]});
  const JointVector seed = a.seed.empty() ? model.neutral() : parse_joint_vector(model, a.seed, "--seed");
  IkOptions opt;
  opt.time_budget_ms = a.budget_ms;
  opt.position_tolerance_m = a.tolerance;
  opt.orientation_tolerance_rad = a.tolerance;
  const std::string frame = a.frame.empty() ? model.tool_frame() : a.frame;
  IkSolver solver(model, frame, opt);
  const IkResult r = solver.solve(target, seed);
  const bool ok = r.success && model.within_limits(r.q);
  const auto names = model.joint_names();
  if (a.json) {
    nlohmann::ordered_json joints;
    if (ok)
      for (int i = 0; i < model.dof(); ++i) joints[names[i]] = r.q[i];
    nlohmann::ordered_json j = {{"frame", frame},
                                {"success", ok},
                                {"joints", ok ? joints : nlohmann::ordered_json(nullptr)},
                                {"position_error_m", r.position_error_m},
                                {"orientation_error_rad", r.orientation_error_rad},
                                {"iterations", r.iterations},
                                {"restarts", r.restarts},
                                {"time_ms", r.time_ms}};
    if (ok) j["min_limit_margin_rad"] = model.min_limit_margin(r.q);
    std::printf("%s\n", j.dump(2).c_str());
  } else if (ok) {
    std::printf("%s reached: ", frame.c_str());
    for (int i = 0; i < model.dof(); ++i) std::printf("%s%s=%.6f", i ? ", " : "", names[i].c_str(), r.q[i]);
    std::printf(" (errors %.2e m, %.2e rad; %d iterations, %.3f ms)\n", r.position_error_m, r.orientation_error_rad,
                r.iterations, r.time_ms);
  }
  if (!ok) {
    std::fprintf(stderr, "grasp ik: unreachable within the joint limits: best position error %.3g m, orientation error %.3g rad after %d iterations (%.2f ms)\n",
                 r.position_error_m, r.orientation_error_rad, r.iterations, r.time_ms);
    return grasp::kExitRuntime;  // the target cannot be reached (README "Exit codes")
  }
  return 0;
}

const bool registered = grasp::cli::register_command(
    {"ik", "Inverse kinematics of a base-frame pose within the joint limits", [](CLI::App& sub) {
       auto a = std::make_shared<IkArgs>();
       sub.add_option("--robot", a->robot, "Robot YAML (e.g. configs/robots/baxter_left.yaml)")->required();
       sub.add_option("--pose", a->pose, "Target x,y,z (m),qx,qy,qz,qw in the base frame")->required();
       sub.add_option("--seed", a->seed, "Seed joint values, comma-separated (default: YAML neutral)");
       sub.add_option("--frame", a->frame, "Frame to place (default: tool_frame)");
       sub.add_option("--budget-ms", a->budget_ms, "Time budget (ms)")->capture_default_str();
       sub.add_option("--tolerance", a->tolerance, "Position (m) and orientation (rad) tolerance")->capture_default_str();
       sub.add_flag("--json", a->json, "Print JSON {joints, success, position_error_m, orientation_error_rad, iterations, time_ms}");
       return [a] { return run_ik(*a); };
     }});

}  // namespace
