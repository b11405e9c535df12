// Robot YAML parsing/validation and the FK / geometric Jacobian of a serial revolute chain.
#include "robot/robot_model.h"

#include <cmath>
#include <set>

#include "common/check.h"
#include "robot/pose_math.h"
#include "robot/yaml_reader.h"

namespace grasp::robot {

struct RobotModelParser {
  const YamlReader& y;

  NamedTransform named_transform(const YAML::Node& node, const std::string& where) const {
    NamedTransform t;
    t.name = y.text(y.required(node, where, "name"), join_key(where, "name"));
    t.transform = origin(node, where);
    return t;
  }

  // xyz (required) and rpy (optional, default 0) of `node`.
  Eigen::Isometry3d origin(const YAML::Node& node, const std::string& where) const {
    const Eigen::Vector3d xyz = y.vector3(y.required(node, where, "xyz"), join_key(where, "xyz"));
    const Eigen::Vector3d rpy =
        y.has(node, "rpy") ? y.vector3(node["rpy"], join_key(where, "rpy")) : Eigen::Vector3d::Zero();
    return make_transform(xyz, rpy);
  }

  Eigen::Vector3d unit_axis(const YAML::Node& node, const std::string& where) const {
    const Eigen::Vector3d a = y.vector3(node, where);
    GRASP_CHECK(a.norm() > 1e-9, y.at(node, where), "expected a non-zero axis, got [", a.x(), ", ", a.y(), ", ", a.z(), "]");
    return a.normalized();
  }

  std::vector<NamedTransform> transform_list(const YAML::Node& root, const std::string& key, bool required) const {
    std::vector<NamedTransform> out;
    if (!required && !y.has(root, key)) return out;
    const YAML::Node list = y.required(root, "", key);
    y.expect_sequence(list, key);
    for (size_t i = 0; i < list.size(); ++i) out.push_back(named_transform(list[i], str_cat(key, "[", i, "]")));
    return out;
  }

  JointSpec joint(const YAML::Node& node, const std::string& where) const {
    JointSpec j;
    j.name = y.text(y.required(node, where, "name"), join_key(where, "name"));
    if (y.has(node, "type")) {
      const std::string type = y.text(node["type"], join_key(where, "type"));
      GRASP_CHECK(type == "revolute", y.at(node["type"], join_key(where, "type")),
                  "expected 'revolute' (the only joint type supported), got '", type, "'");
    }
    j.origin = origin(y.required(node, where, "origin"), join_key(where, "origin"));
    j.axis = unit_axis(y.required(node, where, "axis"), join_key(where, "axis"));
    j.lower = y.number(y.required(node, where, "lower"), join_key(where, "lower"));
    j.upper = y.number(y.required(node, where, "upper"), join_key(where, "upper"));
    GRASP_CHECK(j.lower < j.upper, y.at(node["upper"], join_key(where, "upper")), "expected upper > lower = ", j.lower,
                ", got ", j.upper);
    GRASP_CHECK(j.upper - j.lower <= 2 * M_PI + 1e-9, y.at(node["upper"], join_key(where, "upper")),
                "expected a range of at most 2*pi, got ", j.upper - j.lower);
    j.velocity = y.number(y.required(node, where, "velocity"), join_key(where, "velocity"));
    GRASP_CHECK(j.velocity > 0, y.at(node["velocity"], join_key(where, "velocity")), "expected a positive velocity, got ",
                j.velocity);
    j.effort = y.has(node, "effort") ? y.number(node["effort"], join_key(where, "effort")) : 0.0;
    return j;
  }

  GripperSpec gripper(const YAML::Node& node) const {
    GripperSpec g;
    g.closing_axis = unit_axis(y.required(node, "gripper", "closing_axis"), "gripper.closing_axis");
    g.approach_axis = unit_axis(y.required(node, "gripper", "approach_axis"), "gripper.approach_axis");
    GRASP_CHECK(std::abs(g.closing_axis.dot(g.approach_axis)) < 1e-6, y.at(node["approach_axis"], "gripper.approach_axis"),
                "expected an axis perpendicular to gripper.closing_axis, got a dot product of ",
                g.closing_axis.dot(g.approach_axis));
    g.min_opening_m = y.number(y.required(node, "gripper", "min_opening_m"), "gripper.min_opening_m");
    g.max_opening_m = y.number(y.required(node, "gripper", "max_opening_m"), "gripper.max_opening_m");
    GRASP_CHECK(g.min_opening_m >= 0, y.at(node["min_opening_m"], "gripper.min_opening_m"),
                "expected a non-negative opening, got ", g.min_opening_m);
    GRASP_CHECK(g.max_opening_m > g.min_opening_m, y.at(node["max_opening_m"], "gripper.max_opening_m"),
                "expected more than gripper.min_opening_m = ", g.min_opening_m, ", got ", g.max_opening_m);
    return g;
  }

  RobotModel parse() const {
    const YAML::Node& root = y.root();
    GRASP_CHECK(root.IsMap(), y.source(), ": expected a YAML map at the top level, got ",
                root.IsNull() ? "an empty document" : "something else");
    RobotModel m;
    m.source_ = y.source();
    m.name_ = y.text(y.required(root, "", "name"), "name");
    m.base_frame_ = y.has(root, "base_frame") ? y.text(root["base_frame"], "base_frame") : "base";
    m.mount_ = transform_list(root, "mount", false);
    const YAML::Node joints = y.required(root, "", "joints");
    y.expect_sequence(joints, "joints");
    GRASP_CHECK(joints.size() >= 1 && joints.size() <= static_cast<size_t>(kMaxDof), y.at(joints, "joints"), "expected 1 to ",
                kMaxDof, " joints, got ", joints.size());
    std::set<std::string> names;
    for (size_t i = 0; i < joints.size(); ++i) {
      m.joints_.push_back(joint(joints[i], str_cat("joints[", i, "]")));
      GRASP_CHECK(names.insert(m.joints_.back().name).second, y.at(joints[i], str_cat("joints[", i, "].name")),
                  "expected a unique joint name, got a second '", m.joints_.back().name, "'");
    }
    const int n = m.dof();
    m.lower_.resize(n);
    m.upper_.resize(n);
    for (int i = 0; i < n; ++i) {
      m.lower_[i] = m.joints_[i].lower;
      m.upper_[i] = m.joints_[i].upper;
    }
    m.tip_frames_ = transform_list(root, "tip_frames", true);
    GRASP_CHECK(!m.tip_frames_.empty(), y.at(root["tip_frames"], "tip_frames"), "expected at least one frame, got none");
    m.tool_frame_ = y.text(y.required(root, "", "tool_frame"), "tool_frame");
    bool found = false;
    for (const auto& f : m.tip_frames_) found = found || f.name == m.tool_frame_;
    GRASP_CHECK(found, y.at(root["tool_frame"], "tool_frame"), "expected one of the tip_frames ", m.tip_frame_names(),
                ", got '", m.tool_frame_, "'");
    if (y.has(root, "neutral")) {
      const std::vector<double> v = y.numbers(root["neutral"], "neutral", n);
      m.neutral_ = Eigen::Map<const Eigen::VectorXd>(v.data(), n);
      int bad = -1;
      GRASP_CHECK(m.min_limit_margin(m.neutral_, &bad) >= 0, y.at(root["neutral"], "neutral"),
                  "expected every joint within its limits, got ", m.joints_[bad].name, " = ", m.neutral_[bad], " outside [",
                  m.lower_[bad], ", ", m.upper_[bad], "]");
    } else {
      m.neutral_ = m.mid_range();
    }
    m.gripper_ = gripper(y.required(root, "", "gripper"));
    return m;
  }
};

RobotModel RobotModel::load(const std::string& path) {
  const YamlReader y = YamlReader::from_file(path);
  return RobotModelParser{y}.parse();
}

RobotModel RobotModel::from_yaml_string(const std::string& text, const std::string& source) {
  const YamlReader y = YamlReader::from_string(text, source);
  return RobotModelParser{y}.parse();
}

std::vector<std::string> RobotModel::joint_names() const {
  std::vector<std::string> out;
  for (const auto& j : joints_) out.push_back(j.name);
  return out;
}

std::vector<std::string> RobotModel::tip_frame_names() const {
  std::vector<std::string> out;
  for (const auto& f : tip_frames_) out.push_back(f.name);
  return out;
}

Eigen::Isometry3d RobotModel::mount_transform() const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (const auto& m : mount_) T = T * m.transform;
  return T;
}

Eigen::Isometry3d RobotModel::tip_offset(const std::string& frame) const {
  const std::string& wanted = frame.empty() ? tool_frame_ : frame;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (const auto& f : tip_frames_) {
    T = T * f.transform;
    if (f.name == wanted) return T;
  }
  GRASP_FAIL(source_, ": frame: expected one of ", tip_frame_names(), ", got '", wanted, "'");
}

bool RobotModel::within_limits(const JointVector& q, double slack) const {
  if (q.size() != dof()) return false;
  for (int i = 0; i < dof(); ++i)
    if (!(q[i] >= lower_[i] - slack && q[i] <= upper_[i] + slack)) return false;
  return true;
}

double RobotModel::min_limit_margin(const JointVector& q, int* joint_index) const {
  GRASP_CHECK(q.size() == dof(), "min_limit_margin: expected ", dof(), " joint values, got ", q.size());
  double best = INFINITY;
  int best_i = 0;
  for (int i = 0; i < dof(); ++i) {
    const double m = std::min(q[i] - lower_[i], upper_[i] - q[i]);
    if (m < best || std::isnan(m)) {
      best = std::isnan(m) ? -INFINITY : m;
      best_i = i;
    }
  }
  if (joint_index) *joint_index = best_i;
  return best;
}

Eigen::Isometry3d RobotModel::fk(const JointVector& q, const std::string& frame) const {
  GRASP_CHECK(q.size() == dof(), "fk: expected ", dof(), " joint values, got ", q.size());
  return Kinematics(*this, frame).fk(q);
}

Kinematics::Kinematics(const RobotModel& model, const std::string& frame) : dof_(model.dof()) {
  for (int i = 0; i < dof_; ++i) {
    Eigen::Isometry3d origin = model.joints()[i].origin;
    if (i == 0) origin = model.mount_transform() * origin;
    origin_R_[i] = origin.linear();
    origin_p_[i] = origin.translation();
    axis_[i] = model.joints()[i].axis;
    axis_is_z_[i] = (axis_[i] - Eigen::Vector3d::UnitZ()).norm() < 1e-15;
  }
  const Eigen::Isometry3d tip = model.tip_offset(frame);
  tip_R_ = tip.linear();
  tip_p_ = tip.translation();
}

namespace {

// R <- R · Rot(axis, q), with a fast path for the z axis.
inline void rotate_about(Eigen::Matrix3d& R, const Eigen::Vector3d& axis, bool is_z, double q) {
  const double c = std::cos(q), s = std::sin(q);
  if (is_z) {
    const Eigen::Vector3d c0 = R.col(0), c1 = R.col(1);
    R.col(0) = c * c0 + s * c1;
    R.col(1) = c * c1 - s * c0;
  } else {
    R = R * Eigen::AngleAxisd(q, axis).toRotationMatrix();
  }
}

}  // namespace

Eigen::Isometry3d Kinematics::fk(const JointVector& q) const {
  GRASP_CHECK(q.size() == dof_, "fk: expected ", dof_, " joint values, got ", q.size());
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (int i = 0; i < dof_; ++i) {
    p += R * origin_p_[i];
    R = R * origin_R_[i];
    rotate_about(R, axis_[i], axis_is_z_[i], q[i]);
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = p + R * tip_p_;
  T.linear() = R * tip_R_;
  return T;
}

void Kinematics::fk_jacobian(const JointVector& q, Eigen::Isometry3d& pose, Jacobian& J) const {
  J.resize(6, dof_);
  std::array<Eigen::Vector3d, kMaxDof> joint_p, joint_w;  // joint positions and axes, base frame
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (int i = 0; i < dof_; ++i) {
    p += R * origin_p_[i];
    R = R * origin_R_[i];
    joint_p[i] = p;
    joint_w[i] = axis_is_z_[i] ? Eigen::Vector3d(R.col(2)) : Eigen::Vector3d(R * axis_[i]);
    rotate_about(R, axis_[i], axis_is_z_[i], q[i]);
  }
  const Eigen::Vector3d tip = p + R * tip_p_;
  pose = Eigen::Isometry3d::Identity();
  pose.translation() = tip;
  pose.linear() = R * tip_R_;
  for (int i = 0; i < dof_; ++i) {
    J.block<3, 1>(0, i) = joint_w[i].cross(tip - joint_p[i]);
    J.block<3, 1>(3, i) = joint_w[i];
  }
}

}  // namespace grasp::robot
