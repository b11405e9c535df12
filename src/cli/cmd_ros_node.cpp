// `grasp ros-node`: the ROS 1 node that turns colour + depth frames into Baxter joint targets (src/rosnode).
// Always registered; without roscpp at configure time it says so and exits 2.
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "cli/command.h"
#include "cli/frame_options.h"
#include "cli/precision_option.h"
#include "common/check.h"
#include "common/suggest.h"
#include "rosnode/node_config.h"

namespace {

namespace fs = std::filesystem;
using namespace grasp;

struct RosNodeArgs {
  rosnode::NodeSettings s;
  cli::DetectArgs detect;
  cli::PlanArgs plan;
  std::string precision = "fp32";
};

// Each flag and the ~private parameter it overrides (node_config.h names them).
const std::vector<std::pair<std::string, std::string>> kFlagParams = {
    {"--checkpoint", "checkpoint"}, {"--arch", "arch"}, {"--channel-size", "channel_size"},
    {"--input-channels", "input_channels"}, {"--robot", "robot"}, {"--camera", "camera"}, {"--crop", "crop"},
    {"--crop-size", "crop_size"}, {"--scale", "scale"}, {"--min-distance", "min_distance"}, {"--threshold", "threshold"},
    {"--min-valid-depth", "min_valid_depth"}, {"--smooth-angle", "smooth_angle"}, {"--pregrasp-m", "pregrasp_m"},
    {"--depth-offset-m", "depth_offset_m"}, {"--budget-ms", "budget_ms"}, {"--window-px", "window_px"},
    {"--seed", "seed"}, {"--slop-s", "slop_s"}, {"--queue-size", "queue_size"}, {"--rate", "rate"},
    {"--on-trigger", "on_trigger"}, {"--trigger-max-age-s", "trigger_max_age_s"},
    {"--trigger-timeout-s", "trigger_timeout_s"}, {"--command", "command"}, {"--command-repeat-hz", "command_repeat_hz"},
    {"--command-hold-s", "command_hold_s"}, {"--camera-pose", "camera_pose"}, {"--intrinsics", "intrinsics"},
    {"--transport", "transport"}, {"--base-frame", "base_frame"}, {"--tf-timeout-s", "tf_timeout_s"},
    {"--stale-after-s", "stale_after_s"}, {"--joint-margin-rad", "joint_margin_rad"},
    {"--workspace-min", "workspace_min"}, {"--workspace-max", "workspace_max"},
    {"--max-joint-step-rad", "max_joint_step_rad"}, {"--publish-image", "publish_image"},
    {"--diagnostics-hz", "diagnostics_hz"}};

int run_ros_node_command(RosNodeArgs a, const CLI::App& app, const std::vector<std::string>& extras) {
  // Arguments CLI11 did not take are ROS remappings (NAME:=VALUE, as rosrun and roslaunch pass them).
  std::map<std::string, std::string> remappings;
  for (const std::string& arg : extras) {
    const size_t at = arg.find(":=");
    if (at == std::string::npos || at == 0) {
      std::fprintf(stderr, "grasp: error: ros-node: expected options or ROS remappings NAME:=VALUE, got '%s'\n",
                   arg.c_str());
      return kExitUsage;
    }
    remappings[arg.substr(0, at)] = arg.substr(at + 2);
  }
#ifndef GRASP_HAVE_ROS
  (void)a;
  (void)app;
  GRASP_FAIL("ros-node: this grasp was built without ROS 1 (Debian's roscpp was not found when CMake configured "
             "it); scripts/setup.sh installs libroscpp-dev and the message packages, then reconfigure");
#else
  rosnode::NodeSettings& s = a.s;
  s.detect = static_cast<const app::FrameSettings&>(a.detect);
  s.pregrasp_m = a.plan.pregrasp_m;
  s.depth_offset_m = a.plan.depth_offset_m;
  s.budget_ms = a.plan.budget_ms;
  s.window_px = a.plan.window_px;
  s.seed = a.plan.seed;
  s.remappings = remappings;
  for (const auto& [flag, param] : kFlagParams) {
    const CLI::Option* o = app.get_option_no_throw(flag);
    if (o && o->count() > 0) s.given.insert(param);
  }
  return rosnode::run_ros_node(std::move(s));
#endif
}

const bool registered = grasp::cli::register_command(
    {"ros-node",
     "ROS 1 node: colour + depth image topics -> grasp pose, pre-grasp / grasp JointState, status and (asked) "
     "Baxter JointCommand",
     [](CLI::App& sub) {
       auto a = std::make_shared<RosNodeArgs>();
       rosnode::NodeSettings& s = a->s;
       sub.add_option("--checkpoint", s.checkpoint,
                      "Model weights (safetensors or PyTorch); else the parameter ~checkpoint. Every flag overrides "
                      "the ~private parameter of its name (--slop-s: ~slop_s)");
       sub.add_option("--arch", s.arch, "Architecture (default: from the weights)");
       sub.add_option("--channel-size", s.channel_size, "Channel size (default: from the weights)");
       sub.add_option("--input-channels", s.input_channels, "Input channels 1/3/4 (default: from the weights)");
       sub.add_option("--robot", s.robot, "Robot YAML (e.g. configs/robots/baxter_left.yaml); else ~robot");
       sub.add_option("--camera", s.camera,
                      "Camera YAML, for bags without camera_info: intrinsics of the colour stream and T_base_camera "
                      "(a static transform); its depth_scale is not used (16UC1 is mm, 32FC1 metres). Without it: "
                      "intrinsics from camera_info, the camera pose from tf");
       sub.add_option("--intrinsics", s.intrinsics, "camera_info or yaml (default: yaml with --camera)");
       sub.add_option("--camera-pose", s.camera_pose, "tf or yaml (default: yaml with --camera)");
       sub.add_option("--base-frame", s.base_frame, "The robot's base frame for tf and the outputs (default: the robot YAML's)");
       sub.add_option("--tf-timeout-s", s.tf_timeout_s, "How long a tf lookup at the image stamp may wait (s)")
           ->capture_default_str();
       sub.add_option("--transport", s.transport,
                      "raw (sensor_msgs/Image) or compressed (TOPIC/compressed and TOPIC/compressedDepth)")
           ->capture_default_str();
       CLI::Option* rate = sub.add_option("--rate", s.rate_hz, "Plan at most this many frames per second (0: every new set)")
                               ->capture_default_str();
       sub.add_flag("--on-trigger", s.on_trigger, "Plan once per call of the std_srvs/Trigger service (--trigger-service)")
           ->excludes(rate);
       sub.add_option("--rgb-topic", s.topics.rgb, "Colour image topic (rgb8 or bgr8); camera_info is its sibling")
           ->capture_default_str();
       sub.add_option("--depth-topic", s.topics.depth, "Depth image topic (16UC1 mm or 32FC1 m), aligned to colour")
           ->capture_default_str();
       sub.add_option("--slop-s", s.slop_s, "Synchronise colour, depth (and camera_info) whose stamps lie within this (s)")
           ->capture_default_str();
       sub.add_option("--queue-size", s.queue_size, "ApproximateTime's queue per input")->capture_default_str();
       sub.add_option("--stale-after-s", s.stale_after_s,
                      "No new set for this long: status stale, nothing planned or commanded from older frames (0: never)")
           ->capture_default_str();
       sub.add_option("--trigger-service", s.topics.trigger, "Trigger service name (with --on-trigger)")
           ->capture_default_str();
       sub.add_option("--trigger-max-age-s", s.trigger_max_age_s,
                      "A trigger plans the newest set received at most this long before the call...")
           ->capture_default_str();
       sub.add_option("--trigger-timeout-s", s.trigger_timeout_s, "...or waits this long for a new one")
           ->capture_default_str();
       sub.add_option("--command", s.command,
                      "Also send this target to the arm's joint controller as baxter_core_msgs/JointCommand "
                      "(position mode): none, pregrasp or grasp")
           ->capture_default_str();
       sub.add_option("--command-topic", s.topics.command,
                      "JointCommand topic (default: robot/limb/<left|right>/joint_command from the joint names)");
       sub.add_option("--command-repeat-hz", s.command_repeat_hz,
                      "Re-send the newest JointCommand at this rate (Baxter's controller wants >= 5 Hz; 0: once per plan)")
           ->capture_default_str();
       sub.add_option("--command-hold-s", s.command_hold_s, "...for this long after each plan (s)")->capture_default_str();
       sub.add_option("--joint-margin-rad", s.joint_margin_rad, "Safety envelope: joints at least this far inside their limits")
           ->capture_default_str();
       // x,y,z as one argument (a vector option would also swallow the NAME:=VALUE remappings after it)
       const auto xyz = [](std::vector<double>& to) {
         return [&to](const std::string& text) {
           to.clear();
           std::stringstream in(text);
           for (std::string part; std::getline(in, part, ',');) to.push_back(std::stod(part));
         };
       };
       sub.add_option_function<std::string>("--workspace-min", xyz(s.workspace_min),
                                            "Safety envelope: workspace box corner x,y,z (m, base frame)");
       sub.add_option_function<std::string>("--workspace-max", xyz(s.workspace_max), "...and the opposite corner x,y,z");
       sub.add_option("--max-joint-step-rad", s.max_joint_step_rad,
                      "Safety envelope: largest joint move from the last commanded target (0: no limit)")
           ->capture_default_str();
       sub.add_option("--publish-image", s.publish_image, "Publish grasp/image, the colour frame with the rectangle")
           ->capture_default_str();
       sub.add_option("--diagnostics-hz", s.diagnostics_hz, "diagnostic_msgs/DiagnosticArray on /diagnostics at this rate")
           ->capture_default_str();
       sub.add_option("--name", s.name, "ROS node name")->capture_default_str();
       a->detect.add_to(sub, /*with_top_k=*/false);
       a->plan.add_to(sub);
       grasp::cli::add_precision_option(sub, a->precision);
       sub.allow_extras();  // NAME:=VALUE remappings, checked in the run
       sub.footer(
           "Topics (relative names, in the node's namespace; remap with NAME:=VALUE or __ns:=/NS): inputs "
           "camera/color/image_raw, camera/aligned_depth_to_color/image_raw, camera/color/camera_info, tf; outputs "
           "grasp/pose (PoseStamped, base frame), grasp/joint_target/pregrasp, grasp/joint_target/grasp (JointState), "
           "grasp/status (String), grasp/marker (Marker), grasp/image (Image), /diagnostics, tf frames grasp and "
           "pregrasp, robot/limb/left/joint_command (with --command). docs/ros.md has the details.");
       CLI::App* app = &sub;
       return [a, app] {
         grasp::cli::apply_precision(a->precision);
         return run_ros_node_command(*a, *app, app->remaining());
       };
     }});

}  // namespace
