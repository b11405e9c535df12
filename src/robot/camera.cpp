// Camera YAML parsing/validation and pinhole back-projection.
#include "robot/camera.h"

#include <cmath>

#include "common/check.h"
#include "robot/yaml_reader.h"

namespace grasp::robot {
namespace {

Camera parse_camera(const YamlReader& y) {
  const YAML::Node& root = y.root();
  GRASP_CHECK(root.IsMap(), y.source(), ": expected a YAML map at the top level, got ",
              root.IsNull() ? "an empty document" : "something else");
  Camera c;
  c.source = y.source();
  c.name = y.has(root, "name") ? y.text(root["name"], "name") : "camera";
  c.width = y.integer(y.required(root, "", "width"), "width");
  c.height = y.integer(y.required(root, "", "height"), "height");
  GRASP_CHECK(c.width > 0 && c.height > 0, y.at(root["width"], "width"), "expected a positive image size, got ", c.width,
              "x", c.height);
  const auto positive = [&](const char* key) {
    const double v = y.number(y.required(root, "", key), key);
    GRASP_CHECK(v > 0, y.at(root[key], key), "expected a positive number, got ", v);
    return v;
  };
  c.fx = positive("fx");
  c.fy = positive("fy");
  c.cx = y.number(y.required(root, "", "cx"), "cx");
  c.cy = y.number(y.required(root, "", "cy"), "cy");
  c.depth_scale = positive("depth_scale");
  const YAML::Node tn = y.required(root, "", "T_base_camera");
  const std::vector<double> t = y.numbers(tn, "T_base_camera", 16);
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r)
    for (int k = 0; k < 4; ++k) M(r, k) = t[4 * r + k];
  GRASP_CHECK((M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() < 1e-9, y.at(tn, "T_base_camera"),
              "expected the last row 0 0 0 1 (row-major 4x4), got ", M(3, 0), " ", M(3, 1), " ", M(3, 2), " ", M(3, 3));
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  const double ortho = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  GRASP_CHECK(ortho < 1e-4 && R.determinant() > 0, y.at(tn, "T_base_camera"),
              "expected a rotation (orthonormal, det +1) in the top-left 3x3, got |RᵀR − I| = ", ortho, ", det ",
              R.determinant());
  // Re-orthonormalise the few-digit rotation of a hand-written file.
  Eigen::Quaterniond q(R);
  c.T_base_camera = Eigen::Isometry3d::Identity();
  c.T_base_camera.linear() = q.normalized().toRotationMatrix();
  c.T_base_camera.translation() = M.topRightCorner<3, 1>();
  return c;
}

}  // namespace

Camera Camera::load(const std::string& path) { return parse_camera(YamlReader::from_file(path)); }

Camera Camera::from_yaml_string(const std::string& text, const std::string& source) {
  return parse_camera(YamlReader::from_string(text, source));
}

Eigen::Vector3d Camera::back_project(double x, double y, double depth_m) const {
  return {(x - cx) * depth_m / fx, (y - cy) * depth_m / fy, depth_m};
}

}  // namespace grasp::robot
