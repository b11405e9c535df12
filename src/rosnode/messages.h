// A plan as ROS messages: PoseStamped (base frame), JointState per target, Baxter's JointCommand, and
// the one-line status ("<status>: what; stamp S; latency L ms").
#pragma once
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <baxter_core_msgs/JointCommand.h>
#include <geometry_msgs/PoseStamped.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Header.h>

#include "app/predict_plan.h"
#include "robot/grasp_plan.h"

namespace grasp::rosnode {

geometry_msgs::PoseStamped pose_message(const Eigen::Isometry3d& pose, const std_msgs::Header& header);

// names = the robot's joint names (SDK order), position = the target's joints; no velocity or effort.
sensor_msgs::JointState joint_state_message(const robot::PlanResult& plan, const robot::PlannedTarget& target,
                                            const std_msgs::Header& header);

// Position mode (POSITION_MODE = 1), command = the target's joints, names as the JointState.
baxter_core_msgs::JointCommand joint_command_message(const robot::PlanResult& plan,
                                                     const robot::PlannedTarget& target);

// Per-frame timing, steady clock, milliseconds.
struct FrameTiming {
  double wait_ms = 0;     // from the pair's arrival to the worker taking it
  double decode_ms = 0;   // message → images
  double prepare_ms = 0;  // depth repair, crop
  double network_ms = 0;
  double plan_ms = 0;
  double publish_ms = 0;
  double latency_ms = 0;  // receive → publish, everything above
};

// The status word of a processed frame: "ok", a plan status (robot::to_string), or "no_grasp".
std::string status_word(const app::FrameResult& result);

// "<word>: grasp (x, y) px angle A rad opening W px quality Q -> base (x, y, z) m, gripper O m[: reason];
// stamp S; latency L ms (...)". One line.
std::string status_line(const app::FrameResult& result, double stamp, const FrameTiming& timing);

// Seconds with nanosecond digits, as a ROS stamp prints (1700000000.123456789).
std::string stamp_text(double stamp);

}  // namespace grasp::rosnode
