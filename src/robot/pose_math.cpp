// Rigid-transform helpers: rpy, Rodrigues rotation, the SO(3) log map and quaternion conversion.
#include "robot/pose_math.h"

#include <cmath>

#include "common/check.h"

namespace grasp::robot {

Eigen::Matrix3d rpy_to_matrix(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Isometry3d make_transform(const Eigen::Vector3d& xyz, const Eigen::Vector3d& rpy) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = rpy_to_matrix(rpy.x(), rpy.y(), rpy.z());
  T.translation() = xyz;
  return T;
}

Eigen::Matrix3d axis_rotation(const Eigen::Vector3d& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis).toRotationMatrix();
}

Eigen::Vector3d rotation_log(const Eigen::Matrix3d& R) {
  const Eigen::Vector3d v(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));  // 2·sin(t)·axis
  const double s = 0.5 * v.norm();
  const double c = 0.5 * (R.trace() - 1.0);
  if (c > -0.99) {
    const double theta = std::atan2(s, c);
    // theta / sin(theta) -> 1 as theta -> 0.
    const double scale = s > 1e-12 ? theta / s : 1.0 + theta * theta / 6.0;
    return 0.5 * scale * v;
  }
  // Near pi the skew part loses precision: use the symmetric part (Eigen's angle-axis does this).
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

Eigen::Matrix<double, 6, 1> pose_error(const Eigen::Isometry3d& target, const Eigen::Isometry3d& current) {
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = target.translation() - current.translation();
  e.tail<3>() = rotation_log(target.linear() * current.linear().transpose());
  return e;
}

std::array<double, 4> quaternion_xyzw(const Eigen::Matrix3d& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  const double sign = q.w() < 0 ? -1.0 : 1.0;
  return {sign * q.x(), sign * q.y(), sign * q.z(), sign * q.w()};
}

Eigen::Isometry3d pose_from_xyz_quat(const Eigen::Vector3d& p, const std::array<double, 4>& q_xyzw) {
  Eigen::Quaterniond q(q_xyzw[3], q_xyzw[0], q_xyzw[1], q_xyzw[2]);
  GRASP_CHECK(q.norm() > 1e-9, "pose: expected a non-zero quaternion (x, y, z, w), got norm ", q.norm());
  q.normalize();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = p;
  return T;
}

}  // namespace grasp::robot
