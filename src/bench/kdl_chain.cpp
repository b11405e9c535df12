// KDL chain construction from the robot model and Eigen <-> KDL conversions.
#include "bench/kdl_chain.h"

#include <kdl/segment.hpp>

namespace grasp::bench {

KDL::Frame to_kdl(const Eigen::Isometry3d& T) {
  const Eigen::Matrix3d& R = T.linear();
  const Eigen::Vector3d& p = T.translation();
  return KDL::Frame(KDL::Rotation(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2)),
                    KDL::Vector(p.x(), p.y(), p.z()));
}

Eigen::Isometry3d from_kdl(const KDL::Frame& F) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = F.M(r, c);
    T.translation()[r] = F.p(r);
  }
  return T;
}

KDL::JntArray to_kdl(const JointVector& q) {
  KDL::JntArray out(q.size());
  for (int i = 0; i < q.size(); ++i) out(i) = q[i];
  return out;
}

JointVector from_kdl(const KDL::JntArray& q) {
  JointVector out(q.rows());
  for (unsigned i = 0; i < q.rows(); ++i) out[i] = q(i);
  return out;
}

KDL::Chain to_kdl_chain(const RobotModel& model, const std::string& frame) {
  KDL::Chain chain;
  const auto& joints = model.joints();
  chain.addSegment(KDL::Segment("mount", KDL::Joint(KDL::Joint::None), to_kdl(model.mount_transform() * joints[0].origin)));
  for (size_t i = 0; i < joints.size(); ++i) {
    const Eigen::Vector3d& a = joints[i].axis;
    const bool is_z = (a - Eigen::Vector3d::UnitZ()).norm() < 1e-15;
    const KDL::Joint joint = is_z ? KDL::Joint(joints[i].name, KDL::Joint::RotZ)
                                  : KDL::Joint(joints[i].name, KDL::Vector::Zero(), KDL::Vector(a.x(), a.y(), a.z()),
                                               KDL::Joint::RotAxis);
    const Eigen::Isometry3d tip = i + 1 < joints.size() ? joints[i + 1].origin : model.tip_offset(frame);
    chain.addSegment(KDL::Segment(joints[i].name, joint, to_kdl(tip)));
  }
  return chain;
}

}  // namespace grasp::bench
