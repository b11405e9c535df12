// From an image grasp (pixel, angle, opening) and a depth image to base-frame grasp / pre-grasp poses
// and joint targets for the arm: the function `grasp plan` and `grasp predict` call.
#pragma once
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <string>

#include "robot/camera.h"
#include "robot/ik_solver.h"
#include "robot/robot_model.h"

namespace grasp::robot {

// A grasp in image coordinates: centre x = column, y = row (px); angle_rad counter-clockwise on screen
// (the opening axis runs along (dx, dy) = (cos a, −sin a), the convention of common/grasp.h);
// width_px = gripper opening in pixels (GG-CNN's "width", Grasp::length in common/grasp.h).
struct ImageGrasp {
  double x = 0, y = 0;
  double angle_rad = 0;
  double width_px = 0;
};

struct PlanOptions {
  int depth_window_radius_px = 5;      // median over the (2r+1)² window around the centre
  int min_valid_depth_pixels = 5;      // fewer valid pixels in the window: invalid depth
  double min_depth_m = 0.1, max_depth_m = 5.0;  // valid depth range after depth_scale
  double grasp_depth_offset_m = 0.0;   // tool frame this far beyond the observed surface, along the approach
  double pregrasp_distance_m = 0.10;   // pre-grasp: this far back along the approach axis
  double opening_clearance_m = 0.01;   // commanded opening = object width + clearance (at most the maximum)
  IkOptions ik;                        // budget, tolerances, restarts of both solves
  std::optional<JointVector> seed;     // IK seed for the grasp; default the model's neutral pose
};

enum class PlanStatus { kOk, kInvalidDepth, kOpeningOutOfRange, kGraspUnreachable, kPregraspUnreachable };
const char* to_string(PlanStatus status);

// One pose and its IK answer. `q` is only meaningful when reachable (then within the joint limits).
struct PlannedTarget {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // tool frame in the base frame
  bool solved = false;      // IK was run
  bool reachable = false;   // IK succeeded within tolerance and limits
  IkResult ik;
  double min_limit_margin_rad = 0;
  int min_margin_joint = -1;
};

struct PlanResult {
  PlanStatus status = PlanStatus::kInvalidDepth;
  std::string reason;  // one line; empty when ok
  ImageGrasp image_grasp;
  double depth_m = 0;
  int depth_valid_pixels = 0;
  Eigen::Vector3d camera_point = Eigen::Vector3d::Zero();  // grasp centre on the surface, camera frame
  Eigen::Vector3d base_point = Eigen::Vector3d::Zero();    // the same in the base frame
  double chosen_angle_rad = 0;   // angle_rad or angle_rad + pi, whichever keeps the last joint farther from its limits
  double object_width_m = 0;     // opening width measured at the grasp depth
  double gripper_opening_m = 0;  // commanded opening
  bool pose_valid = false;       // target_pose computed (depth valid)
  Eigen::Isometry3d target_pose = Eigen::Isometry3d::Identity();
  PlannedTarget pregrasp, grasp;
  // Context for the JSON.
  std::vector<std::string> joint_names;
  std::string robot, camera, base_frame, tool_frame;
  double gripper_min_m = 0, gripper_max_m = 0;

  bool ok() const { return status == PlanStatus::kOk; }
};

// Reads a depth image unchanged (Cornell: float32 metres; RealSense: 16-bit units), one channel.
cv::Mat read_depth_image(const std::string& path);

// Robust depth at (x, y): median of the valid values (finite, within [min, max] after scale) in the
// window; returns the number of valid pixels through `valid` (0 → NaN).
double robust_depth(const cv::Mat& depth, double depth_scale, double x, double y, const PlanOptions& options,
                    int* valid);

// The opening of an image grasp in metres: the two ends of its axis back-projected at the robust
// depth of its centre; NaN when that depth is invalid (too few valid pixels in the window).
double measured_opening_m(const Camera& camera, const cv::Mat& depth, const ImageGrasp& grasp, const PlanOptions& options);

// Top-down tool orientation: approach axis to −Z of the base, closing axis along the image angle
// (projected onto the base XY plane).
Eigen::Matrix3d top_down_orientation(const RobotModel& model, const Camera& camera, double angle_rad);

// The whole pipeline: depth → camera point → base point → top-down target → IK (grasp, pre-grasp) for
// angle and angle + pi, keeping the better. Never puts a joint vector outside the limits in the result.
// Throws grasp::Error for malformed input (image size different from the camera's, centre outside).
PlanResult plan_grasp(const RobotModel& model, const Camera& camera, const cv::Mat& depth, const ImageGrasp& grasp,
                      const PlanOptions& options = {});

// The `grasp plan` JSON: image_grasp, target_pose {position, quaternion_xyzw}, gripper_opening_m,
// targets.pregrasp / targets.grasp {joints (SDK names → rad, or null), reachable, position_error_m,
// orientation_error_rad, min_limit_margin_rad, ...}, status, success, reason.
nlohmann::ordered_json to_json(const PlanResult& result);

}  // namespace grasp::robot
