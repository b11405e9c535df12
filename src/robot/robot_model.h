// Serial-arm description read from the project's robot YAML, and fast FK / geometric Jacobian.
#pragma once
#include <Eigen/Geometry>
#include <array>
#include <string>
#include <vector>

namespace grasp::robot {

inline constexpr int kMaxDof = 10;
// Joint-space vector [dof], stored inline (no heap allocation in the IK loop).
using JointVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxDof, 1>;
// Geometric Jacobian [6, dof], rows [v; w] in the base frame at the frame origin.
using Jacobian = Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, kMaxDof>;

struct NamedTransform {
  std::string name;
  Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();
};

// One revolute joint: fixed origin (relative to the previous joint's frame), then rotation about axis.
struct JointSpec {
  std::string name;
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  // unit, in the joint frame
  double lower = 0, upper = 0;                       // rad
  double velocity = 0, effort = 0;                   // rad/s, N·m
};

// Parallel gripper: finger travel and approach directions in the tool frame, opening range (m).
struct GripperSpec {
  Eigen::Vector3d closing_axis = Eigen::Vector3d::UnitY();
  Eigen::Vector3d approach_axis = Eigen::Vector3d::UnitZ();
  double min_opening_m = 0, max_opening_m = 0;
};

class RobotModel {
 public:
  // Reads and validates a robot YAML (see configs/robots/baxter_left.yaml); errors name file and key.
  static RobotModel load(const std::string& path);
  // The same from YAML text; `source` names it in errors.
  static RobotModel from_yaml_string(const std::string& text, const std::string& source);

  const std::string& name() const { return name_; }
  const std::string& base_frame() const { return base_frame_; }
  const std::string& source() const { return source_; }
  int dof() const { return static_cast<int>(joints_.size()); }
  const std::vector<JointSpec>& joints() const { return joints_; }
  std::vector<std::string> joint_names() const;
  const JointVector& lower() const { return lower_; }
  const JointVector& upper() const { return upper_; }
  const JointVector& neutral() const { return neutral_; }
  JointVector mid_range() const { return 0.5 * (lower_ + upper_); }
  const std::vector<NamedTransform>& mount() const { return mount_; }
  const std::vector<NamedTransform>& tip_frames() const { return tip_frames_; }
  const std::string& tool_frame() const { return tool_frame_; }
  const GripperSpec& gripper() const { return gripper_; }

  // base → frame in which the first joint origin is given (product of `mount`).
  Eigen::Isometry3d mount_transform() const;
  // Last joint frame (after its rotation) → `frame` (one of tip_frames; "" = tool frame).
  Eigen::Isometry3d tip_offset(const std::string& frame) const;
  std::vector<std::string> tip_frame_names() const;

  // True when lower - slack <= q <= upper + slack for every joint (and q has dof entries).
  bool within_limits(const JointVector& q, double slack = 0.0) const;
  // Smallest distance to a limit over the joints (negative when outside) and the joint index.
  double min_limit_margin(const JointVector& q, int* joint_index = nullptr) const;

  // FK of `frame` ("" = tool frame) in the base frame; throws on a wrong-sized q.
  Eigen::Isometry3d fk(const JointVector& q, const std::string& frame = "") const;

 private:
  std::string name_, base_frame_, source_, tool_frame_;
  std::vector<NamedTransform> mount_, tip_frames_;
  std::vector<JointSpec> joints_;
  JointVector lower_, upper_, neutral_;
  GripperSpec gripper_;
  friend struct RobotModelParser;
};

// FK and Jacobian for one frame of a model, with everything precomputed: the IK inner loop.
class Kinematics {
 public:
  explicit Kinematics(const RobotModel& model, const std::string& frame = "");
  int dof() const { return dof_; }
  Eigen::Isometry3d fk(const JointVector& q) const;
  // Pose of the frame and its geometric Jacobian [6, dof] (base frame, rows [v; w]).
  void fk_jacobian(const JointVector& q, Eigen::Isometry3d& pose, Jacobian& J) const;

 private:
  int dof_ = 0;
  // Rotation/translation of joint i's origin relative to the frame of joint i-1 after its rotation
  // (for i = 0: relative to the base, mount included).
  std::array<Eigen::Matrix3d, kMaxDof> origin_R_;
  std::array<Eigen::Vector3d, kMaxDof> origin_p_;
  std::array<Eigen::Vector3d, kMaxDof> axis_;
  std::array<bool, kMaxDof> axis_is_z_{};
  Eigen::Matrix3d tip_R_;
  Eigen::Vector3d tip_p_;
};

}  // namespace grasp::robot
