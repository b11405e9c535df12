// Settings of `grasp ros-node`, in plain C++ (no ROS header): the CLI fills NodeSettings whether or not
// ROS 1 was found at configure time; run_ros_node (built only with roscpp) overlays the node's ~private
// parameters (a flag given on the command line wins), checks them once and runs the node.
#pragma once
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "app/frame_settings.h"
#include "app/predict_plan.h"
#include "nn/models/grasp_model.h"
#include "robot/camera.h"
#include "robot/grasp_plan.h"
#include "robot/robot_model.h"
#include "rosnode/safety_envelope.h"

namespace grasp::rosnode {

// Topic and service names. Relative names resolve in the node's namespace (the root one by default:
// "grasp/pose" is /grasp/pose); every name can also be remapped the ROS way (NAME:=NEW). The colour
// topic's camera_info is its sibling (camera/color/camera_info), as image_transport names it.
struct Topics {
  std::string rgb = "camera/color/image_raw";                    // sensor_msgs/Image, rgb8 | bgr8
  std::string depth = "camera/aligned_depth_to_color/image_raw";  // sensor_msgs/Image, 16UC1 (mm) | 32FC1 (m)
  std::string pose = "grasp/pose";                                // geometry_msgs/PoseStamped, robot base frame
  std::string pregrasp = "grasp/joint_target/pregrasp";           // sensor_msgs/JointState
  std::string grasp = "grasp/joint_target/grasp";                 // sensor_msgs/JointState
  std::string status = "grasp/status";                            // std_msgs/String, one line per frame
  std::string marker = "grasp/marker";                            // visualization_msgs/Marker, base frame
  std::string image = "grasp/image";                              // sensor_msgs/Image, rgb8, the rectangle drawn
  std::string command;                                            // baxter_core_msgs/JointCommand; "" = default_command_topic
  std::string trigger = "grasp/plan";                             // std_srvs/Trigger (--on-trigger)
};

// Which joint target goes to the arm's joint controller as a JointCommand (position mode).
enum class CommandTarget { kNone, kPregrasp, kGrasp };
// Where the camera → base transform comes from: tf2 at the image stamp, or the camera YAML's matrix.
enum class CameraPoseSource { kTf, kYaml };
// Where the intrinsics come from: sensor_msgs/CameraInfo (synchronised with the images), or the YAML.
enum class IntrinsicsSource { kCameraInfo, kYaml };
// raw: sensor_msgs/Image through image_transport; compressed: TOPIC/compressed (colour) and
// TOPIC/compressedDepth (depth) as sensor_msgs/CompressedImage, decoded with OpenCV.
enum class Transport { kRaw, kCompressed };

// Every setting as a user gives it. Each has a ~private parameter of the name in the comment (read by
// read_parameters) and, in the CLI, a flag; `given` holds the parameter names whose flag was on the
// command line: those keep the flag's value.
struct NodeSettings {
  std::string checkpoint, arch;            // ~checkpoint ~arch
  int channel_size = 0, input_channels = 0;  // ~channel_size ~input_channels
  std::string robot;                       // ~robot: robot YAML
  std::string camera;                      // ~camera: camera YAML ("" = camera_info and tf)
  app::FrameSettings detect;               // ~crop ~crop_size ~scale ~min_distance ~threshold ~min_valid_depth ~smooth_angle
  double pregrasp_m = 0.10, depth_offset_m = 0.0, budget_ms = 5.0;  // ~pregrasp_m ~depth_offset_m ~budget_ms
  int window_px = 5;                       // ~window_px
  std::string seed;                        // ~seed
  Topics topics;                           // (flags --rgb-topic ...; remap them otherwise)
  double slop_s = 0.015;                   // ~slop_s: ApproximateTime's largest stamp spread of a set
  int queue_size = 5;                      // ~queue_size: ApproximateTime's queue per input
  double rate_hz = 0;                      // ~rate: at most this many plans per second; 0: every new set
  bool on_trigger = false;                 // ~on_trigger
  double trigger_max_age_s = 0.5, trigger_timeout_s = 5.0;  // ~trigger_max_age_s ~trigger_timeout_s
  std::string command = "none";            // ~command: none | pregrasp | grasp
  double command_repeat_hz = 0, command_hold_s = 5.0;  // ~command_repeat_hz ~command_hold_s
  std::string camera_pose;                 // ~camera_pose: tf | yaml ("": yaml with ~camera, else tf)
  std::string intrinsics;                  // ~intrinsics: camera_info | yaml ("": yaml with ~camera, else camera_info)
  std::string transport = "raw";           // ~transport: raw | compressed
  std::string base_frame;                  // ~base_frame ("": the robot YAML's)
  double tf_timeout_s = 0.2;               // ~tf_timeout_s: how long a lookup at the image stamp may wait
  double stale_after_s = 2.0;              // ~stale_after_s: no new set for this long → `stale` (0: never)
  double joint_margin_rad = 0.02;          // ~joint_margin_rad
  std::vector<double> workspace_min, workspace_max;  // ~workspace_min ~workspace_max: [x, y, z] in base_frame
  double max_joint_step_rad = 0;           // ~max_joint_step_rad (0: no limit)
  bool publish_image = true;               // ~publish_image: grasp/image
  double diagnostics_hz = 1.0;             // ~diagnostics_hz
  std::string name = "grasp";              // node name (--name)
  std::map<std::string, std::string> remappings;  // NAME:=VALUE arguments (__ns, __name, __master, topics)
  std::set<std::string> given;
};

// What the node runs with: NodeSettings checked and loaded (model, robot, camera, enums).
struct NodeConfig {
  std::string checkpoint;
  std::shared_ptr<nn::GraspModel> model;
  robot::RobotModel robot;
  std::optional<robot::Camera> camera;  // the YAML, when given
  app::FrameOptions frame;
  robot::PlanOptions plan;
  Topics topics;
  double slop_s = 0.015;
  int queue_size = 5;
  double rate_hz = 0;
  bool on_trigger = false;
  double trigger_max_age_s = 0.5, trigger_timeout_s = 5.0;
  CommandTarget command = CommandTarget::kNone;
  double command_repeat_hz = 0, command_hold_s = 5.0;
  CameraPoseSource camera_pose = CameraPoseSource::kTf;
  IntrinsicsSource intrinsics = IntrinsicsSource::kCameraInfo;
  Transport transport = Transport::kRaw;
  std::string base_frame;
  double tf_timeout_s = 0.2, stale_after_s = 2.0;
  SafetyEnvelope envelope;
  bool publish_image = true;
  double diagnostics_hz = 1.0;
};

// Checks the values (grasp::Error naming the flag and the parameter) and loads the files: the model,
// the robot and (if given) the camera YAML. `need_all`: a missing checkpoint or robot is an error
// (false before the parameters are read: only what is given is checked). `loaded`: a model already
// loaded from the same checkpoint (kept instead of loading it again).
NodeConfig make_config(const NodeSettings& s, bool need_all, const NodeConfig* loaded = nullptr);

// baxter_core_msgs/JointCommand's topic for the robot's arm: robot/limb/<left|right>/joint_command from
// the joint names' prefix (left_s0 → left), else robot/limb/<robot name>/joint_command.
std::string default_command_topic(const robot::RobotModel& robot);

// Starts the node (ros::init with the remappings), waits for the ROS master, reads the ~private
// parameters, subscribes, and plans until shutdown (SIGINT, SIGTERM, rosnode kill). Returns the
// process exit code. Defined in the grasp_rosnode library, built only when roscpp is found (the CLI
// then defines GRASP_HAVE_ROS).
int run_ros_node(NodeSettings settings);

}  // namespace grasp::rosnode
