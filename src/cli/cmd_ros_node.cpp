// `grasp ros-node`: the ROS 1 node that turns colour + depth frames into Baxter joint targets (src/rosnode).
// Always registered; without roscpp at configure time it says so and exits 2.
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "cli/command.h"
#include "cli/frame_options.h"
#include "cli/precision_option.h"
#include "common/check.h"
#include "common/suggest.h"
#include "robot/camera.h"
#include "robot/robot_model.h"
#include "rosnode/node_config.h"

namespace {

namespace fs = std::filesystem;
using namespace grasp;

struct RosNodeArgs {
  cli::ModelArgs model;
  cli::DetectArgs detect;
  cli::PlanArgs plan;
  std::string robot, camera, command = "none", name = "grasp", precision = "fp32";
  rosnode::Topics topics;
  double slop_s = 0.015, rate_hz = 0, trigger_max_age_s = 0.5, trigger_timeout_s = 5.0;
  double command_repeat_hz = 0, command_hold_s = 5.0;
  bool on_trigger = false;
};

int run_ros_node_command(const RosNodeArgs& a, const std::vector<std::string>& extras) {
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
  GRASP_FAIL("ros-node: this grasp was built without ROS 1 (Debian's roscpp was not found when CMake configured "
             "it); scripts/setup.sh installs libroscpp-dev and the message packages, then reconfigure");
#else
  for (const auto& [flag, file] :
       {std::pair{"--checkpoint", a.model.checkpoint}, {"--robot", a.robot}, {"--camera", a.camera}})
    GRASP_CHECK(fs::is_regular_file(file), flag, ": expected an existing file, got '", file, "'", did_you_mean_path(file));
  GRASP_CHECK(a.slop_s >= 0, "--slop-s: expected a non-negative number of seconds, got ", a.slop_s);
  GRASP_CHECK(a.rate_hz >= 0, "--rate: expected a non-negative rate (Hz; 0 = every new pair), got ", a.rate_hz);
  GRASP_CHECK(a.trigger_max_age_s >= 0 && a.trigger_timeout_s > 0,
              "--trigger-max-age-s / --trigger-timeout-s: expected >= 0 and > 0 seconds, got ", a.trigger_max_age_s,
              " and ", a.trigger_timeout_s);
  GRASP_CHECK(a.command_repeat_hz >= 0 && a.command_hold_s >= 0,
              "--command-repeat-hz / --command-hold-s: expected non-negative numbers, got ", a.command_repeat_hz,
              " and ", a.command_hold_s);
  GRASP_CHECK(a.command == "none" || a.command == "pregrasp" || a.command == "grasp",
              "--command: expected none, pregrasp or grasp, got '", a.command, "'");
  rosnode::NodeConfig cfg;
  cfg.frame = a.detect.frame_options();
  cfg.robot = robot::RobotModel::load(a.robot);
  cfg.camera = robot::Camera::load(a.camera);
  cfg.plan = a.plan.plan_options(cfg.robot);
  cfg.model = a.model.load();  // before ROS starts, so that a bad file fails at once
  cfg.topics = a.topics;
  cfg.slop_s = a.slop_s;
  cfg.rate_hz = a.rate_hz;
  cfg.on_trigger = a.on_trigger;
  cfg.trigger_max_age_s = a.trigger_max_age_s;
  cfg.trigger_timeout_s = a.trigger_timeout_s;
  cfg.command = a.command == "pregrasp" ? rosnode::CommandTarget::kPregrasp
                : a.command == "grasp"  ? rosnode::CommandTarget::kGrasp
                                        : rosnode::CommandTarget::kNone;
  cfg.command_repeat_hz = a.command_repeat_hz;
  cfg.command_hold_s = a.command_hold_s;
  cfg.node_name = a.name;
  cfg.remappings = remappings;
  return rosnode::run_ros_node(std::move(cfg));
#endif
}

const bool registered = grasp::cli::register_command(
    {"ros-node",
     "ROS 1 node: colour + depth image topics -> grasp pose, pre-grasp / grasp JointState, status and (asked) "
     "Baxter JointCommand",
     [](CLI::App& sub) {
       auto a = std::make_shared<RosNodeArgs>();
       a->model.add_to(sub);
       sub.add_option("--robot", a->robot, "Robot YAML (e.g. configs/robots/baxter_left.yaml)")->required();
       sub.add_option("--camera", a->camera,
                      "Camera YAML: intrinsics of the colour stream (depth aligned to it) and T_base_camera; its "
                      "depth_scale is not used (16UC1 is mm, 32FC1 metres)")
           ->required();
       CLI::Option* rate = sub.add_option("--rate", a->rate_hz, "Plan at most this many frames per second (0: every new pair)")
                               ->capture_default_str();
       sub.add_flag("--on-trigger", a->on_trigger, "Plan once per call of the std_srvs/Trigger service (--trigger-service)")
           ->excludes(rate);
       sub.add_option("--rgb-topic", a->topics.rgb, "Colour image topic (rgb8 or bgr8)")->capture_default_str();
       sub.add_option("--depth-topic", a->topics.depth, "Depth image topic (16UC1 mm or 32FC1 m), aligned to colour")
           ->capture_default_str();
       sub.add_option("--slop-s", a->slop_s, "Pair colour and depth whose stamps differ by at most this (s)")
           ->capture_default_str();
       sub.add_option("--trigger-service", a->topics.trigger, "Trigger service name (with --on-trigger)")
           ->capture_default_str();
       sub.add_option("--trigger-max-age-s", a->trigger_max_age_s,
                      "A trigger plans the newest pair received at most this long before the call...")
           ->capture_default_str();
       sub.add_option("--trigger-timeout-s", a->trigger_timeout_s, "...or waits this long for a new one")
           ->capture_default_str();
       sub.add_option("--command", a->command,
                      "Also send this target to the arm's joint controller as baxter_core_msgs/JointCommand "
                      "(position mode): none, pregrasp or grasp")
           ->capture_default_str();
       sub.add_option("--command-topic", a->topics.command,
                      "JointCommand topic (default: robot/limb/<left|right>/joint_command from the joint names)");
       sub.add_option("--command-repeat-hz", a->command_repeat_hz,
                      "Re-send the newest JointCommand at this rate (Baxter's controller wants >= 5 Hz; 0: once per plan)")
           ->capture_default_str();
       sub.add_option("--command-hold-s", a->command_hold_s, "...for this long after each plan (s)")->capture_default_str();
       sub.add_option("--name", a->name, "ROS node name")->capture_default_str();
       a->detect.add_to(sub, /*with_top_k=*/false);
       a->plan.add_to(sub);
       grasp::cli::add_precision_option(sub, a->precision);
       sub.allow_extras();  // NAME:=VALUE remappings, checked in the run
       sub.footer(
           "Topics (relative names, in the node's namespace; remap with NAME:=VALUE or __ns:=/NS): inputs "
           "camera/color/image_raw, camera/aligned_depth_to_color/image_raw; outputs grasp/pose (PoseStamped, "
           "base frame), grasp/joint_target/pregrasp, grasp/joint_target/grasp (JointState), grasp/status (String), "
           "robot/limb/left/joint_command (with --command). docs/ros.md has the details.");
       CLI::App* app = &sub;
       return [a, app] {
         grasp::cli::apply_precision(a->precision);
         return run_ros_node_command(*a, app->remaining());
       };
     }});

}  // namespace
