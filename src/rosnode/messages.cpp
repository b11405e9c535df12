// Plan → ROS messages and the status line.
#include "rosnode/messages.h"

#include <cmath>
#include <cstdio>

#include "common/check.h"
#include "robot/pose_math.h"

namespace grasp::rosnode {

geometry_msgs::PoseStamped pose_message(const Eigen::Isometry3d& pose, const std_msgs::Header& header) {
  geometry_msgs::PoseStamped m;
  m.header = header;
  m.pose.position.x = pose.translation().x();
  m.pose.position.y = pose.translation().y();
  m.pose.position.z = pose.translation().z();
  const auto q = robot::quaternion_xyzw(pose.linear());  // the `grasp plan` JSON's quaternion
  m.pose.orientation.x = q[0];
  m.pose.orientation.y = q[1];
  m.pose.orientation.z = q[2];
  m.pose.orientation.w = q[3];
  return m;
}

sensor_msgs::JointState joint_state_message(const robot::PlanResult& plan, const robot::PlannedTarget& target,
                                            const std_msgs::Header& header) {
  GRASP_CHECK(target.reachable, "joint_state_message: expected a reachable target (never a joint vector that misses)");
  sensor_msgs::JointState m;
  m.header = header;
  m.name = plan.joint_names;
  for (size_t i = 0; i < plan.joint_names.size(); ++i) m.position.push_back(target.ik.q[static_cast<int>(i)]);
  return m;
}

baxter_core_msgs::JointCommand joint_command_message(const robot::PlanResult& plan,
                                                     const robot::PlannedTarget& target) {
  GRASP_CHECK(target.reachable, "joint_command_message: expected a reachable target");
  baxter_core_msgs::JointCommand m;
  m.mode = baxter_core_msgs::JointCommand::POSITION_MODE;
  m.names = plan.joint_names;
  for (size_t i = 0; i < plan.joint_names.size(); ++i) m.command.push_back(target.ik.q[static_cast<int>(i)]);
  return m;
}

std::string status_word(const app::FrameResult& r) {
  if (!r.planned) return "no_grasp";
  return robot::to_string(r.plan.status);
}

std::string stamp_text(double stamp) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9f", stamp);
  return buf;
}

std::string status_line(const app::FrameResult& r, double stamp, const FrameTiming& t) {
  char buf[512];
  std::string what;
  if (!r.planned) {
    what = r.plan_failure.empty() ? "no grasp" : r.plan_failure;
  } else {
    const robot::PlanResult& p = r.plan;
    const robot::ImageGrasp& g = p.image_grasp;
    const Grasp& chosen = r.planned_rank > 0 ? r.planned_grasp : r.predict.grasps.front();
    std::snprintf(buf, sizeof buf, "grasp (%.1f, %.1f) px angle %.2f deg opening %.1f px quality %.3f", g.x, g.y,
                  g.angle_rad * 180.0 / M_PI, g.width_px, chosen.quality);
    what = buf;
    if (r.planned_rank > 1)
      what += str_cat(" (detection ", r.planned_rank, "; ", r.refused.size(), " stronger refused, the first: ",
                      robot::to_string(r.refused.front().status), ")");
    if (p.pose_valid) {
      const Eigen::Vector3d b = p.target_pose.translation();
      std::snprintf(buf, sizeof buf, " -> base (%.4f, %.4f, %.4f) m, gripper %.4f m", b.x(), b.y(), b.z(),
                    p.gripper_opening_m);
      what += buf;
    }
    if (!p.ok()) what += ": " + p.reason;
  }
  std::snprintf(buf, sizeof buf,
                "; stamp %s; latency %.1f ms (wait %.1f, decode %.1f, prepare %.1f, network %.1f, plan %.1f, "
                "publish %.1f)",
                stamp_text(stamp).c_str(), t.latency_ms, t.wait_ms, t.decode_ms, t.prepare_ms, t.network_ms, t.plan_ms,
                t.publish_ms);
  return status_word(r) + ": " + what + buf;
}

}  // namespace grasp::rosnode
