// `grasp fk`: forward kinematics of a joint vector for a frame of the robot YAML (base frame output).
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "cli/command.h"
#include "robot/pose_math.h"
#include "robot/robot_model.h"
#include "robot/text_parse.h"

namespace {

struct FkArgs {
  std::string robot, q, frame;
  bool json = false;
};

int run_fk(const FkArgs& a) {
  using namespace grasp::robot;
  const RobotModel model = RobotModel::load(a.robot);
  const JointVector q = parse_joint_vector(model, a.q, "--q");
  const std::string frame = a.frame.empty() ? model.tool_frame() : a.frame;
  const Eigen::Isometry3d T = model.fk(q, frame);
  const auto quat = quaternion_xyzw(T.linear());
  const Eigen::Vector3d p = T.translation();
  if (a.json) {
    nlohmann::ordered_json j = {{"frame", frame},
                                {"base_frame", model.base_frame()},
                                {"position", {p.x(), p.y(), p.z()}},
                                {"quaternion_xyzw", {quat[0], quat[1], quat[2], quat[3]}}};
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("%s in %s: position [%.6f, %.6f, %.6f] m, quaternion xyzw [%.6f, %.6f, %.6f, %.6f]\n", frame.c_str(),
                model.base_frame().c_str(), p.x(), p.y(), p.z(), quat[0], quat[1], quat[2], quat[3]);
  }
  return 0;
}

const bool registered = grasp::cli::register_command(
    {"fk", "Forward kinematics: tool/frame pose of a joint vector (robot YAML)", [](CLI::App& sub) {
       auto a = std::make_shared<FkArgs>();
       sub.add_option("--robot", a->robot, "Robot YAML (e.g. configs/robots/baxter_left.yaml)")->required();
       sub.add_option("--q", a->q, "Joint values in rad, comma-separated in YAML order (s0,s1,e0,e1,w0,w1,w2)")->required();
       sub.add_option("--frame", a->frame, "Frame: one of the YAML tip_frames (default: tool_frame)");
       sub.add_flag("--json", a->json, "Print JSON {frame, position, quaternion_xyzw}");
       return [a] { return run_fk(*a); };
     }});

}  // namespace
