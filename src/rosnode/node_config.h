// Settings of `grasp ros-node`, in plain C++ (no ROS header): the CLI fills them whether or not ROS 1
// was found at configure time; run_ros_node (built only with roscpp) runs them.
#pragma once
#include <map>
#include <memory>
#include <string>

#include "app/predict_plan.h"
#include "nn/models/grasp_model.h"
#include "robot/camera.h"
#include "robot/grasp_plan.h"
#include "robot/robot_model.h"

namespace grasp::rosnode {

// Topic and service names. Relative names resolve in the node's namespace (the root one by default:
// "grasp/pose" is /grasp/pose); every name can also be remapped the ROS way (NAME:=NEW).
struct Topics {
  std::string rgb = "camera/color/image_raw";                    // sensor_msgs/Image, rgb8 | bgr8
  std::string depth = "camera/aligned_depth_to_color/image_raw";  // sensor_msgs/Image, 16UC1 (mm) | 32FC1 (m)
  std::string pose = "grasp/pose";                                // geometry_msgs/PoseStamped, robot base frame
  std::string pregrasp = "grasp/joint_target/pregrasp";           // sensor_msgs/JointState
  std::string grasp = "grasp/joint_target/grasp";                 // sensor_msgs/JointState
  std::string status = "grasp/status";                            // std_msgs/String, one line per frame
  std::string command;                                            // baxter_core_msgs/JointCommand; "" = default_command_topic
  std::string trigger = "grasp/plan";                             // std_srvs/Trigger (--on-trigger)
};

// Which joint target goes to the arm's joint controller as a JointCommand (position mode).
enum class CommandTarget { kNone, kPregrasp, kGrasp };

struct NodeConfig {
  std::shared_ptr<nn::GraspModel> model;
  robot::RobotModel robot;
  robot::Camera camera;
  app::FrameOptions frame;   // crop, detection, depth repair: `grasp predict`'s
  robot::PlanOptions plan;    // `grasp plan`'s
  Topics topics;
  double slop_s = 0.015;      // largest |stamp difference| of a colour/depth pair (approximate time)
  double rate_hz = 0;         // at most this many plans per second; 0: every new pair (the newest when busy)
  bool on_trigger = false;    // plan only when the trigger service is called
  double trigger_max_age_s = 0.5;  // a trigger uses a pair received at most this long before the call...
  double trigger_timeout_s = 5.0;  // ...or waits this long for a new one
  CommandTarget command = CommandTarget::kNone;
  double command_repeat_hz = 0;    // re-send the newest JointCommand at this rate (Baxter needs >= 5 Hz)...
  double command_hold_s = 5.0;     // ...for this long after each plan
  std::string node_name = "grasp";
  std::map<std::string, std::string> remappings;  // NAME:=VALUE arguments (__ns, __name, __master, topics)
};

// baxter_core_msgs/JointCommand's topic for the robot's arm: robot/limb/<left|right>/joint_command from
// the joint names' prefix (left_s0 → left), else robot/limb/<robot name>/joint_command.
std::string default_command_topic(const robot::RobotModel& robot);

// Starts the node (ros::init with the remappings), waits for the ROS master, subscribes, and plans until
// shutdown (SIGINT, SIGTERM, rosnode kill). Returns the process exit code. Defined in the grasp_rosnode
// library, which is built only when roscpp is found (the CLI then defines GRASP_HAVE_ROS).
int run_ros_node(NodeConfig config);

}  // namespace grasp::rosnode
