// Rigid-transform helpers for the robot module: rpy, axis rotations, pose error (log map), quaternions.
#pragma once
#include <Eigen/Geometry>
#include <array>

namespace grasp::robot {

// URDF fixed-axis roll-pitch-yaw: R = Rz(yaw)·Ry(pitch)·Rx(roll).
Eigen::Matrix3d rpy_to_matrix(double roll, double pitch, double yaw);

// Transform from a translation (m) and URDF rpy (rad).
Eigen::Isometry3d make_transform(const Eigen::Vector3d& xyz, const Eigen::Vector3d& rpy);

// Rotation by `angle` about the unit vector `axis` (Rodrigues).
Eigen::Matrix3d axis_rotation(const Eigen::Vector3d& axis, double angle);

// Rotation vector w (angle·axis, |w| in [0, pi]) with exp([w]x) = R; robust near 0 and pi.
Eigen::Vector3d rotation_log(const Eigen::Matrix3d& R);

// The 6-vector [p_target - p; log(R_target·Rᵀ)] in the base frame: what a base-frame twist
// applied to `current` for unit time would need to reach `target` (first order).
Eigen::Matrix<double, 6, 1> pose_error(const Eigen::Isometry3d& target, const Eigen::Isometry3d& current);

// Quaternion (x, y, z, w) of R, sign chosen so that w >= 0.
std::array<double, 4> quaternion_xyzw(const Eigen::Matrix3d& R);

// Pose from position and quaternion (x, y, z, w); the quaternion is normalised (must be non-zero).
Eigen::Isometry3d pose_from_xyz_quat(const Eigen::Vector3d& p, const std::array<double, 4>& q_xyzw);

}  // namespace grasp::robot
