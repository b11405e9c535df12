// The safety envelope: each check refuses with its own status word and the numbers that failed.
#include "rosnode/safety_envelope.h"

#include <cmath>

#include "common/check.h"

namespace grasp::rosnode {

std::optional<EnvelopeRefusal> check_envelope(const SafetyEnvelope& e, const robot::RobotModel& robot,
                                              const robot::PlanResult& plan, const robot::PlannedTarget& commanded,
                                              const std::optional<robot::JointVector>& last_commanded) {
  const std::vector<std::string> names = robot.joint_names();
  for (const auto& [what, target] : {std::pair<const char*, const robot::PlannedTarget*>{"pregrasp", &plan.pregrasp},
                                     {"grasp", &plan.grasp}}) {
    if (!target->reachable) return EnvelopeRefusal{"joint_margin", str_cat(what, " target not reachable")};
    int joint = 0;
    const double margin = robot.min_limit_margin(target->ik.q, &joint);
    if (margin < e.joint_margin_rad)
      return EnvelopeRefusal{"joint_margin", str_cat(what, " joint ", names.at(size_t(joint)), " is ", margin,
                                                     " rad inside its limit, the envelope wants ", e.joint_margin_rad)};
    const Eigen::Vector3d p = target->pose.translation();
    for (int k = 0; k < 3; ++k)
      if (!(p[k] >= e.box_min[k] && p[k] <= e.box_max[k]))
        return EnvelopeRefusal{"outside_workspace",
                               str_cat(what, " tool position (", p.x(), ", ", p.y(), ", ", p.z(), ") m lies outside the ",
                                       "workspace box [", e.box_min.x(), ", ", e.box_min.y(), ", ", e.box_min.z(), "] .. [",
                                       e.box_max.x(), ", ", e.box_max.y(), ", ", e.box_max.z(), "]")};
  }
  if (last_commanded && e.max_joint_step_rad > 0) {
    GRASP_CHECK(last_commanded->size() == commanded.ik.q.size(), "check_envelope: joint vectors of different sizes");
    for (int i = 0; i < commanded.ik.q.size(); ++i) {
      const double step = std::abs(commanded.ik.q[i] - (*last_commanded)[i]);
      if (step > e.max_joint_step_rad)
        return EnvelopeRefusal{"joint_step", str_cat("joint ", names.at(size_t(i)), " would move ", step,
                                                     " rad from the last commanded target, more than ",
                                                     e.max_joint_step_rad)};
    }
  }
  return std::nullopt;
}

}  // namespace grasp::rosnode
