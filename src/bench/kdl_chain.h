// Builds an orocos-kdl chain from the same robot YAML model (grasp ik-bench compares with KDL's solvers: the
// only user of KDL, so the product links it only here).
#pragma once
#include <kdl/chain.hpp>
#include <kdl/frames.hpp>
#include <kdl/jntarray.hpp>

#include "robot/robot_model.h"

namespace grasp::bench {

using robot::JointVector;
using robot::RobotModel;

// base → `frame` ("" = tool frame): one fixed segment for the mount and the first joint origin, then
// one segment per joint (rotation, then the next joint's origin; the last carries the tip offset).
KDL::Chain to_kdl_chain(const RobotModel& model, const std::string& frame = "");

KDL::Frame to_kdl(const Eigen::Isometry3d& T);
Eigen::Isometry3d from_kdl(const KDL::Frame& F);
KDL::JntArray to_kdl(const JointVector& q);
JointVector from_kdl(const KDL::JntArray& q);

}  // namespace grasp::bench
