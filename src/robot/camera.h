// Pinhole depth camera read from the project's camera YAML: intrinsics, depth scale, camera→base pose.
#pragma once
#include <Eigen/Geometry>
#include <string>

namespace grasp::robot {

struct Camera {
  std::string name;
  int width = 0, height = 0;             // image size the intrinsics belong to (px)
  double fx = 0, fy = 0, cx = 0, cy = 0;  // px
  double depth_scale = 1.0;              // metres per depth unit (0.001 for z16 mm, 1.0 for float metres)
  // Camera frame (x right, y down, z forward) → robot base frame; the eye-to-hand calibration result.
  Eigen::Isometry3d T_base_camera = Eigen::Isometry3d::Identity();
  std::string source;

  // Reads and validates keys width, height, fx, fy, cx, cy, depth_scale, T_base_camera (16 numbers,
  // row-major) and an optional name; errors name the file and the key.
  static Camera load(const std::string& path);
  static Camera from_yaml_string(const std::string& text, const std::string& source);

  // Pixel (x = column, y = row) at depth d (m) → camera-frame point ((x−cx)·d/fx, (y−cy)·d/fy, d).
  Eigen::Vector3d back_project(double x, double y, double depth_m) const;
  Eigen::Vector3d to_base(const Eigen::Vector3d& p_camera) const { return T_base_camera * p_camera; }
};

}  // namespace grasp::robot
