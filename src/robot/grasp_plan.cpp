// The grasp planning pipeline: robust depth, back-projection, top-down target, IK for grasp and
// pre-grasp (angle or angle + pi), and its JSON.
#include "robot/grasp_plan.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <vector>

#include "common/check.h"
#include "common/image_header.h"
#include "robot/pose_math.h"

namespace grasp::robot {

const char* to_string(PlanStatus status) {
  switch (status) {
    case PlanStatus::kOk: return "ok";
    case PlanStatus::kInvalidDepth: return "invalid_depth";
    case PlanStatus::kOpeningOutOfRange: return "opening_out_of_range";
    case PlanStatus::kGraspUnreachable: return "grasp_unreachable";
    case PlanStatus::kPregraspUnreachable: return "pregrasp_unreachable";
  }
  return "unknown";
}

cv::Mat read_depth_image(const std::string& path) {
  check_image_size_before_decoding(path);
  const cv::Mat depth = cv::imread(path, cv::IMREAD_UNCHANGED);
  GRASP_CHECK(!depth.empty(), path, ": expected a readable depth image (TIFF/PNG), got nothing (missing or not an image)");
  GRASP_CHECK(depth.channels() == 1, path, ": expected a single-channel depth image, got ", depth.channels(), " channels");
  return depth;
}

namespace {

double depth_value(const cv::Mat& depth, int r, int c) {
  switch (depth.depth()) {
    case CV_32F: return depth.at<float>(r, c);
    case CV_64F: return depth.at<double>(r, c);
    case CV_16U: return depth.at<uint16_t>(r, c);
    case CV_16S: return depth.at<int16_t>(r, c);
    case CV_8U: return depth.at<uint8_t>(r, c);
    case CV_32S: return depth.at<int32_t>(r, c);
    default: GRASP_FAIL("depth: expected a depth image of float or integer pixels, got signed 8-bit or 16-bit float ones");
  }
}

}  // namespace

double robust_depth(const cv::Mat& depth, double depth_scale, double x, double y, const PlanOptions& options,
                    int* valid) {
  const int cx = static_cast<int>(std::lround(x)), cy = static_cast<int>(std::lround(y));
  const int r = std::max(0, options.depth_window_radius_px);
  std::vector<double> values;
  for (int row = std::max(0, cy - r); row <= std::min(depth.rows - 1, cy + r); ++row)
    for (int col = std::max(0, cx - r); col <= std::min(depth.cols - 1, cx + r); ++col) {
      const double d = depth_value(depth, row, col) * depth_scale;
      if (std::isfinite(d) && d >= options.min_depth_m && d <= options.max_depth_m) values.push_back(d);
    }
  if (valid) *valid = static_cast<int>(values.size());
  if (values.empty()) return NAN;
  const size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  if (values.size() % 2) return values[mid];
  const double upper = values[mid];
  return 0.5 * (upper + *std::max_element(values.begin(), values.begin() + mid));
}

Eigen::Matrix3d top_down_orientation(const RobotModel& model, const Camera& camera, double angle_rad) {
  const Eigen::Vector3d closing_camera(std::cos(angle_rad), -std::sin(angle_rad), 0.0);  // image y points down
  Eigen::Vector3d b = camera.T_base_camera.linear() * closing_camera;
  b.z() = 0.0;
  GRASP_CHECK(b.norm() > 1e-6, "plan: expected the image grasp axis to have a horizontal component in the base frame, "
              "got a vertical one (camera looking horizontally?)");
  b.normalize();
  const Eigen::Vector3d down(0, 0, -1);
  Eigen::Matrix3d world, tool;
  world << b, down, b.cross(down);
  const GripperSpec& g = model.gripper();
  tool << g.closing_axis, g.approach_axis, g.closing_axis.cross(g.approach_axis);
  return world * tool.transpose();  // maps closing_axis → b and approach_axis → down
}

namespace {

void solve_target(IkSolver& solver, const RobotModel& model, const JointVector& seed, PlannedTarget& target) {
  target.solved = true;
  target.ik = solver.solve(target.pose, seed);
  target.reachable = target.ik.success && model.within_limits(target.ik.q);
  target.min_limit_margin_rad = model.min_limit_margin(target.ik.q, &target.min_margin_joint);
}

struct Candidate {
  double angle = 0;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  PlannedTarget grasp, pregrasp;
  bool ok() const { return grasp.reachable && pregrasp.reachable; }
  // Distance of the last joint (the wrist roll, w2 on Baxter) from its nearer limit, worst of both targets.
  double last_joint_margin(const RobotModel& m) const {
    const int i = m.dof() - 1;
    const auto margin = [&](const JointVector& q) { return std::min(q[i] - m.lower()[i], m.upper()[i] - q[i]); };
    return std::min(margin(grasp.ik.q), margin(pregrasp.ik.q));
  }
};

std::string fmt(double v) { return str_cat(std::round(v * 1e6) / 1e6); }

}  // namespace

namespace {

// The two ends of the image grasp axis back-projected at `depth_m`: their distance.
double opening_at_depth(const Camera& camera, const ImageGrasp& grasp, double depth_m) {
  const double hx = 0.5 * grasp.width_px * std::cos(grasp.angle_rad), hy = -0.5 * grasp.width_px * std::sin(grasp.angle_rad);
  return (camera.back_project(grasp.x + hx, grasp.y + hy, depth_m) - camera.back_project(grasp.x - hx, grasp.y - hy, depth_m))
      .norm();
}

}  // namespace

double measured_opening_m(const Camera& camera, const cv::Mat& depth, const ImageGrasp& grasp, const PlanOptions& options) {
  int valid = 0;
  const double d = robust_depth(depth, camera.depth_scale, grasp.x, grasp.y, options, &valid);
  if (valid < std::max(1, options.min_valid_depth_pixels)) return std::numeric_limits<double>::quiet_NaN();
  return opening_at_depth(camera, grasp, d);
}

PlanResult plan_grasp(const RobotModel& model, const Camera& camera, const cv::Mat& depth, const ImageGrasp& grasp,
                      const PlanOptions& options) {
  GRASP_CHECK(!depth.empty() && depth.channels() == 1, "plan: expected a single-channel depth image, got ",
              depth.empty() ? "an empty one" : str_cat(depth.channels(), " channels"));
  GRASP_CHECK(depth.cols == camera.width && depth.rows == camera.height, "plan: expected a depth image of ", camera.width,
              "x", camera.height, " (", camera.source, "), got ", depth.cols, "x", depth.rows);
  GRASP_CHECK(std::isfinite(grasp.x) && std::isfinite(grasp.y) && grasp.x >= 0 && grasp.y >= 0 && grasp.x <= depth.cols - 1 &&
                  grasp.y <= depth.rows - 1,
              "plan: expected the grasp centre inside the ", depth.cols, "x", depth.rows, " image, got (", grasp.x, ", ",
              grasp.y, ")");
  GRASP_CHECK(std::isfinite(grasp.angle_rad), "plan: expected a finite grasp angle, got ", grasp.angle_rad);
  GRASP_CHECK(std::isfinite(grasp.width_px) && grasp.width_px > 0, "plan: expected a positive grasp width in pixels, got ",
              grasp.width_px);
  GRASP_CHECK(options.pregrasp_distance_m >= 0, "plan: expected a non-negative pre-grasp distance, got ",
              options.pregrasp_distance_m);

  PlanResult r;
  r.image_grasp = grasp;
  r.joint_names = model.joint_names();
  r.robot = model.name();
  r.camera = camera.name;
  r.base_frame = model.base_frame();
  r.tool_frame = model.tool_frame();
  r.gripper_min_m = model.gripper().min_opening_m;
  r.gripper_max_m = model.gripper().max_opening_m;
  r.chosen_angle_rad = grasp.angle_rad;

  r.depth_m = robust_depth(depth, camera.depth_scale, grasp.x, grasp.y, options, &r.depth_valid_pixels);
  if (r.depth_valid_pixels < std::max(1, options.min_valid_depth_pixels)) {
    const int side = 2 * std::max(0, options.depth_window_radius_px) + 1;
    r.status = PlanStatus::kInvalidDepth;
    r.reason = str_cat("invalid depth: ", r.depth_valid_pixels, " valid pixels (need ", options.min_valid_depth_pixels,
                       ") within [", options.min_depth_m, ", ", options.max_depth_m, "] m in the ", side, "x", side,
                       " window at (", grasp.x, ", ", grasp.y, ") with depth_scale ", camera.depth_scale);
    return r;
  }
  r.camera_point = camera.back_project(grasp.x, grasp.y, r.depth_m);
  r.base_point = camera.to_base(r.camera_point);

  r.object_width_m = opening_at_depth(camera, grasp, r.depth_m);
  const GripperSpec& g = model.gripper();
  r.gripper_opening_m = std::min(r.object_width_m + options.opening_clearance_m, g.max_opening_m);
  const bool opening_ok = r.object_width_m >= g.min_opening_m && r.object_width_m <= g.max_opening_m;

  // Two candidates: the grasp axis is symmetric, so angle and angle + pi are the same grasp.
  const Eigen::Vector3d approach_down(0, 0, -1);
  IkSolver solver(model, "", options.ik);
  const JointVector seed = options.seed ? *options.seed : model.neutral();
  GRASP_CHECK(seed.size() == model.dof(), "plan: expected an IK seed of ", model.dof(), " joints, got ", seed.size());
  Candidate cands[2];
  for (int k = 0; k < 2; ++k) {
    Candidate& c = cands[k];
    c.angle = grasp.angle_rad + k * M_PI;
    c.pose.linear() = top_down_orientation(model, camera, c.angle);
    c.pose.translation() = r.base_point + options.grasp_depth_offset_m * approach_down;
    c.grasp.pose = c.pose;
    c.pregrasp.pose = c.pose;
    c.pregrasp.pose.translation() -= options.pregrasp_distance_m * approach_down;
    solve_target(solver, model, seed, c.grasp);
    // The pre-grasp starts from the grasp solution, so that the approach is a short joint motion.
    if (c.grasp.reachable) solve_target(solver, model, c.grasp.ik.q, c.pregrasp);
  }
  int best = 0;
  if (cands[0].ok() && cands[1].ok())
    best = cands[1].last_joint_margin(model) > cands[0].last_joint_margin(model) ? 1 : 0;
  else if (!cands[0].ok())
    best = cands[1].ok() || (cands[1].grasp.reachable && !cands[0].grasp.reachable) ? 1 : 0;
  const Candidate& c = cands[best];
  r.chosen_angle_rad = c.angle;
  r.pose_valid = true;
  r.target_pose = c.pose;
  r.grasp = c.grasp;
  r.pregrasp = c.pregrasp;

  const auto ik_line = [](const PlannedTarget& t) {
    return str_cat("best position error ", fmt(t.ik.position_error_m), " m, orientation error ",
                   fmt(t.ik.orientation_error_rad), " rad after ", t.ik.iterations, " iterations, ", t.ik.restarts,
                   " restarts");
  };
  const Eigen::Vector3d p = c.pose.translation();
  const std::string where = str_cat("(", fmt(p.x()), ", ", fmt(p.y()), ", ", fmt(p.z()), ") m");
  if (!c.grasp.reachable) {
    r.status = PlanStatus::kGraspUnreachable;
    r.reason = str_cat("grasp pose at ", where, " unreachable within the joint limits: ", ik_line(c.grasp));
  } else if (!c.pregrasp.reachable) {
    r.status = PlanStatus::kPregraspUnreachable;
    r.reason = str_cat("pre-grasp pose ", options.pregrasp_distance_m, " m above ", where, " unreachable: ", ik_line(c.pregrasp));
  } else if (!opening_ok) {
    r.status = PlanStatus::kOpeningOutOfRange;
    r.reason = str_cat("opening: the grasp needs ", fmt(r.object_width_m), " m, the gripper spans [", g.min_opening_m, ", ",
                       g.max_opening_m, "] m");
  } else {
    r.status = PlanStatus::kOk;
  }
  return r;
}

namespace {

nlohmann::ordered_json vec_json(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

nlohmann::ordered_json pose_json(const Eigen::Isometry3d& T) {
  const auto q = quaternion_xyzw(T.linear());
  return {{"position", vec_json(T.translation())}, {"quaternion_xyzw", {q[0], q[1], q[2], q[3]}}};
}

nlohmann::ordered_json target_json(const PlanResult& r, const PlannedTarget& t, bool pose_valid) {
  nlohmann::ordered_json j;
  j["reachable"] = t.reachable;
  if (pose_valid) {
    j["pose"] = pose_json(t.pose);
  } else {
    j["pose"] = nullptr;
  }
  if (t.reachable) {
    nlohmann::ordered_json joints;
    for (size_t i = 0; i < r.joint_names.size(); ++i) joints[r.joint_names[i]] = t.ik.q[static_cast<int>(i)];
    j["joints"] = joints;
    j["min_limit_margin_rad"] = t.min_limit_margin_rad;
    j["min_margin_joint"] = r.joint_names[t.min_margin_joint];
  } else {
    j["joints"] = nullptr;  // never a joint vector that does not reach the pose
    j["min_limit_margin_rad"] = nullptr;
    j["min_margin_joint"] = nullptr;
  }
  if (t.solved) {
    j["position_error_m"] = t.ik.position_error_m;
    j["orientation_error_rad"] = t.ik.orientation_error_rad;
    j["iterations"] = t.ik.iterations;
    j["time_ms"] = t.ik.time_ms;
  } else {
    j["position_error_m"] = nullptr;
    j["orientation_error_rad"] = nullptr;
    j["iterations"] = 0;
    j["time_ms"] = 0.0;
  }
  return j;
}

}  // namespace

nlohmann::ordered_json to_json(const PlanResult& r) {
  nlohmann::ordered_json j;
  j["success"] = r.ok();
  j["status"] = to_string(r.status);
  j["reason"] = r.reason;
  j["robot"] = r.robot;
  j["camera"] = r.camera;
  j["base_frame"] = r.base_frame;
  j["tool_frame"] = r.tool_frame;
  j["image_grasp"] = {{"x", r.image_grasp.x},
                      {"y", r.image_grasp.y},
                      {"angle_deg", r.image_grasp.angle_rad * 180.0 / M_PI},
                      {"angle_rad", r.image_grasp.angle_rad},
                      {"width_px", r.image_grasp.width_px}};
  j["depth_m"] = r.depth_valid_pixels > 0 ? nlohmann::ordered_json(r.depth_m) : nlohmann::ordered_json(nullptr);
  j["depth_valid_pixels"] = r.depth_valid_pixels;
  if (r.pose_valid) {
    j["camera_point_m"] = vec_json(r.camera_point);
    j["base_point_m"] = vec_json(r.base_point);
    j["gripper_angle_deg"] = r.chosen_angle_rad * 180.0 / M_PI;
    j["gripper_angle_rad"] = r.chosen_angle_rad;
    j["target_pose"] = pose_json(r.target_pose);
    j["object_width_m"] = r.object_width_m;
    j["gripper_opening_m"] = r.gripper_opening_m;
  } else {
    for (const char* k : {"camera_point_m", "base_point_m", "gripper_angle_deg", "gripper_angle_rad", "target_pose", "object_width_m",
                          "gripper_opening_m"})
      j[k] = nullptr;
  }
  j["gripper_range_m"] = {r.gripper_min_m, r.gripper_max_m};
  j["targets"] = {{"pregrasp", target_json(r, r.pregrasp, r.pose_valid)}, {"grasp", target_json(r, r.grasp, r.pose_valid)}};
  return j;
}

}  // namespace grasp::robot
