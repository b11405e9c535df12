// The safety envelope of the joint targets the node publishes and commands: joint limits with a
// margin, a workspace box in the base frame, a largest joint step from the last commanded target.
#pragma once
#include <optional>
#include <string>

#include <Eigen/Core>

#include "robot/grasp_plan.h"
#include "robot/robot_model.h"

namespace grasp::rosnode {

struct SafetyEnvelope {
  double joint_margin_rad = 0.02;  // every joint at least this far inside its limits
  Eigen::Vector3d box_min = Eigen::Vector3d::Constant(-1e9), box_max = Eigen::Vector3d::Constant(1e9);  // base frame, m
  double max_joint_step_rad = 0;   // largest |q - last commanded| of any joint; 0: no limit
};

// A refusal: the status word (joint_margin | outside_workspace | joint_step) and one line.
struct EnvelopeRefusal {
  std::string word, reason;
};

// Checks an ok plan's two targets (limits with margin; tool positions inside the box) and, when
// `last_commanded` is given, the step of `commanded` from it. nullopt: inside the envelope.
std::optional<EnvelopeRefusal> check_envelope(const SafetyEnvelope& envelope, const robot::RobotModel& robot,
                                              const robot::PlanResult& plan, const robot::PlannedTarget& commanded,
                                              const std::optional<robot::JointVector>& last_commanded);

}  // namespace grasp::rosnode
