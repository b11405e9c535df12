// read_parameters: one line per setting; a parameter of the wrong XML-RPC type is an error, not ignored.
#include "rosnode/parameters.h"

#include "common/check.h"

namespace grasp::rosnode {
namespace {

template <class T>
void take(const ros::NodeHandle& nh, const NodeSettings& s, const std::string& name, T& value) {
  if (s.given.count(name) || !nh.hasParam(name)) return;
  T v{};
  GRASP_CHECK(nh.getParam(name, v), "parameter ", nh.resolveName(name), ": expected a value of another type");
  value = v;
}

}  // namespace

void read_parameters(const ros::NodeHandle& nh, NodeSettings& s) {
  take(nh, s, "checkpoint", s.checkpoint);
  take(nh, s, "arch", s.arch);
  take(nh, s, "channel_size", s.channel_size);
  take(nh, s, "input_channels", s.input_channels);
  take(nh, s, "robot", s.robot);
  take(nh, s, "camera", s.camera);
  take(nh, s, "crop", s.detect.crop);
  take(nh, s, "crop_size", s.detect.crop_size);
  take(nh, s, "scale", s.detect.scale);
  take(nh, s, "min_distance", s.detect.min_distance);
  take(nh, s, "threshold", s.detect.threshold);
  take(nh, s, "min_valid_depth", s.detect.min_valid_depth);
  take(nh, s, "smooth_angle", s.detect.smooth_angle);
  take(nh, s, "pregrasp_m", s.pregrasp_m);
  take(nh, s, "depth_offset_m", s.depth_offset_m);
  take(nh, s, "budget_ms", s.budget_ms);
  take(nh, s, "window_px", s.window_px);
  take(nh, s, "seed", s.seed);
  take(nh, s, "slop_s", s.slop_s);
  take(nh, s, "queue_size", s.queue_size);
  take(nh, s, "rate", s.rate_hz);
  take(nh, s, "on_trigger", s.on_trigger);
  take(nh, s, "trigger_max_age_s", s.trigger_max_age_s);
  take(nh, s, "trigger_timeout_s", s.trigger_timeout_s);
  take(nh, s, "command", s.command);
  take(nh, s, "command_repeat_hz", s.command_repeat_hz);
  take(nh, s, "command_hold_s", s.command_hold_s);
  take(nh, s, "camera_pose", s.camera_pose);
  take(nh, s, "intrinsics", s.intrinsics);
  take(nh, s, "transport", s.transport);
  take(nh, s, "base_frame", s.base_frame);
  take(nh, s, "tf_timeout_s", s.tf_timeout_s);
  take(nh, s, "stale_after_s", s.stale_after_s);
  take(nh, s, "joint_margin_rad", s.joint_margin_rad);
  take(nh, s, "workspace_min", s.workspace_min);
  take(nh, s, "workspace_max", s.workspace_max);
  take(nh, s, "max_joint_step_rad", s.max_joint_step_rad);
  take(nh, s, "publish_image", s.publish_image);
  take(nh, s, "diagnostics_hz", s.diagnostics_hz);
}

}  // namespace grasp::rosnode
