// make_config: every check of a setting in one place, each error naming the flag and the parameter.
#include "rosnode/node_config.h"

#include <filesystem>

#include "common/check.h"
#include "common/suggest.h"
#include "nn/checkpoint.h"
#include "robot/text_parse.h"

namespace grasp::rosnode {
namespace {

namespace fs = std::filesystem;

std::string both(const std::string& flag, const std::string& param) { return flag + " (~" + param + ")"; }

void check_file(const std::string& path, const std::string& flag, const std::string& param) {
  GRASP_CHECK(fs::is_regular_file(path), both(flag, param), ": expected an existing file, got '", path, "'",
              did_you_mean_path(path));
}

Eigen::Vector3d box_corner(const std::vector<double>& v, double fill, const std::string& flag, const std::string& param) {
  if (v.empty()) return Eigen::Vector3d::Constant(fill);
  GRASP_CHECK(v.size() == 3, both(flag, param), ": expected [x, y, z] in metres, got ", v.size(), " numbers");
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

}  // namespace

NodeConfig make_config(const NodeSettings& s, bool need_all, const NodeConfig* loaded) {
  NodeConfig c;
  GRASP_CHECK(s.slop_s >= 0, both("--slop-s", "slop_s"), ": expected a non-negative number of seconds, got ", s.slop_s);
  GRASP_CHECK(s.queue_size >= 1, both("--queue-size", "queue_size"), ": expected at least 1, got ", s.queue_size);
  GRASP_CHECK(s.rate_hz >= 0, both("--rate", "rate"), ": expected a non-negative rate (Hz; 0 = every new pair), got ",
              s.rate_hz);
  GRASP_CHECK(!(s.rate_hz > 0 && s.on_trigger), "--rate (~rate) and --on-trigger (~on_trigger) exclude each other");
  GRASP_CHECK(s.trigger_max_age_s >= 0 && s.trigger_timeout_s > 0,
              "--trigger-max-age-s / --trigger-timeout-s (~trigger_max_age_s / ~trigger_timeout_s): expected >= 0 and "
              "> 0 seconds, got ",
              s.trigger_max_age_s, " and ", s.trigger_timeout_s);
  GRASP_CHECK(s.command_repeat_hz >= 0 && s.command_hold_s >= 0,
              "--command-repeat-hz / --command-hold-s (~command_repeat_hz / ~command_hold_s): expected non-negative "
              "numbers, got ",
              s.command_repeat_hz, " and ", s.command_hold_s);
  GRASP_CHECK(s.command == "none" || s.command == "pregrasp" || s.command == "grasp", both("--command", "command"),
              ": expected none, pregrasp or grasp, got '", s.command, "'");
  c.command = s.command == "pregrasp" ? CommandTarget::kPregrasp
              : s.command == "grasp"  ? CommandTarget::kGrasp
                                      : CommandTarget::kNone;
  GRASP_CHECK(s.camera_pose.empty() || s.camera_pose == "tf" || s.camera_pose == "yaml",
              both("--camera-pose", "camera_pose"), ": expected tf or yaml, got '", s.camera_pose, "'");
  GRASP_CHECK(s.intrinsics.empty() || s.intrinsics == "camera_info" || s.intrinsics == "yaml",
              both("--intrinsics", "intrinsics"), ": expected camera_info or yaml, got '", s.intrinsics, "'");
  GRASP_CHECK(s.transport == "raw" || s.transport == "compressed", both("--transport", "transport"),
              ": expected raw or compressed, got '", s.transport, "'");
  const bool yaml = !s.camera.empty();
  c.camera_pose = s.camera_pose == "tf" || (s.camera_pose.empty() && !yaml) ? CameraPoseSource::kTf : CameraPoseSource::kYaml;
  c.intrinsics = s.intrinsics == "camera_info" || (s.intrinsics.empty() && !yaml) ? IntrinsicsSource::kCameraInfo
                                                                                  : IntrinsicsSource::kYaml;
  GRASP_CHECK(yaml || (c.camera_pose == CameraPoseSource::kTf && c.intrinsics == IntrinsicsSource::kCameraInfo),
              "--camera-pose yaml / --intrinsics yaml need a camera YAML (--camera, ~camera)");
  c.transport = s.transport == "compressed" ? Transport::kCompressed : Transport::kRaw;
  GRASP_CHECK(s.tf_timeout_s >= 0 && s.stale_after_s >= 0, both("--tf-timeout-s", "tf_timeout_s"), " / ",
              both("--stale-after-s", "stale_after_s"), ": expected non-negative seconds, got ", s.tf_timeout_s, " and ",
              s.stale_after_s);
  GRASP_CHECK(s.joint_margin_rad >= 0 && s.max_joint_step_rad >= 0, both("--joint-margin-rad", "joint_margin_rad"),
              " / ", both("--max-joint-step-rad", "max_joint_step_rad"), ": expected non-negative radians, got ",
              s.joint_margin_rad, " and ", s.max_joint_step_rad);
  GRASP_CHECK(s.diagnostics_hz > 0, both("--diagnostics-hz", "diagnostics_hz"), ": expected a positive rate, got ",
              s.diagnostics_hz);
  c.envelope.joint_margin_rad = s.joint_margin_rad;
  c.envelope.max_joint_step_rad = s.max_joint_step_rad;
  c.envelope.box_min = box_corner(s.workspace_min, -1e9, "--workspace-min", "workspace_min");
  c.envelope.box_max = box_corner(s.workspace_max, 1e9, "--workspace-max", "workspace_max");
  GRASP_CHECK((c.envelope.box_min.array() < c.envelope.box_max.array()).all(),
              "--workspace-min / --workspace-max (~workspace_min / ~workspace_max): expected min < max on every axis");
  c.frame = app::frame_options(s.detect);
  c.topics = s.topics;
  c.slop_s = s.slop_s;
  c.queue_size = s.queue_size;
  c.rate_hz = s.rate_hz;
  c.on_trigger = s.on_trigger;
  c.trigger_max_age_s = s.trigger_max_age_s;
  c.trigger_timeout_s = s.trigger_timeout_s;
  c.command_repeat_hz = s.command_repeat_hz;
  c.command_hold_s = s.command_hold_s;
  c.tf_timeout_s = s.tf_timeout_s;
  c.stale_after_s = s.stale_after_s;
  c.publish_image = s.publish_image;
  c.diagnostics_hz = s.diagnostics_hz;

  if (need_all) {
    GRASP_CHECK(!s.checkpoint.empty(), "no model: give --checkpoint or set the parameter ~checkpoint");
    GRASP_CHECK(!s.robot.empty(), "no robot: give --robot or set the parameter ~robot");
  }
  if (!s.checkpoint.empty()) check_file(s.checkpoint, "--checkpoint", "checkpoint");
  if (!s.robot.empty()) check_file(s.robot, "--robot", "robot");
  if (yaml) check_file(s.camera, "--camera", "camera");
  if (!s.robot.empty()) {
    c.robot = robot::RobotModel::load(s.robot);
    c.plan.pregrasp_distance_m = s.pregrasp_m;
    c.plan.grasp_depth_offset_m = s.depth_offset_m;
    c.plan.depth_window_radius_px = s.window_px;
    c.plan.ik.time_budget_ms = s.budget_ms;
    if (!s.seed.empty()) c.plan.seed = robot::parse_joint_vector(c.robot, s.seed, "--seed (~seed)");
    c.base_frame = s.base_frame.empty() ? c.robot.base_frame() : s.base_frame;
  }
  if (yaml) c.camera = robot::Camera::load(s.camera);
  c.checkpoint = s.checkpoint;
  if (loaded && loaded->model && loaded->checkpoint == s.checkpoint) {
    c.model = loaded->model;
  } else if (!s.checkpoint.empty()) {
    nn::ModelOverrides overrides;
    if (!s.arch.empty()) overrides.arch = s.arch;
    if (s.channel_size > 0) overrides.channel_size = s.channel_size;
    if (s.input_channels > 0) overrides.input_channels = s.input_channels;
    c.model = nn::load_model(s.checkpoint, overrides);
  }
  return c;
}

}  // namespace grasp::rosnode
