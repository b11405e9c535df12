// Parsing of comma-separated number lists given on the command line ("0.1,0.2,0.3").
#pragma once
#include <string>
#include <vector>

#include "robot/robot_model.h"

namespace grasp::robot {

// Exactly `expected` finite numbers separated by commas (spaces allowed); `what` names the option.
std::vector<double> parse_number_list(const std::string& text, size_t expected, const std::string& what);

// A joint vector of the model's dof from "q1,...,qn", checked against the joint limits.
JointVector parse_joint_vector(const RobotModel& model, const std::string& text, const std::string& what);

}  // namespace grasp::robot
