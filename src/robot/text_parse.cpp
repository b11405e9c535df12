// Comma-separated number lists for the robot CLI commands.
#include "robot/text_parse.h"

#include <cmath>
#include <cstdlib>
#include <sstream>

#include "common/check.h"

namespace grasp::robot {

std::vector<double> parse_number_list(const std::string& text, size_t expected, const std::string& what) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const size_t b = item.find_first_not_of(" \t"), e = item.find_last_not_of(" \t");
    GRASP_CHECK(b != std::string::npos, what, ": expected ", expected, " comma-separated numbers, got an empty item in '",
                text, "'");
    const std::string token = item.substr(b, e - b + 1);
    char* end = nullptr;
    const double v = std::strtod(token.c_str(), &end);
    GRASP_CHECK(end && *end == '\0' && std::isfinite(v), what, ": expected a number, got '", token, "'");
    out.push_back(v);
  }
  GRASP_CHECK(out.size() == expected, what, ": expected ", expected, " comma-separated numbers, got ", out.size(), " in '",
              text, "'");
  return out;
}

JointVector parse_joint_vector(const RobotModel& model, const std::string& text, const std::string& what) {
  const std::vector<double> v = parse_number_list(text, model.dof(), what);
  JointVector q(model.dof());
  for (int i = 0; i < model.dof(); ++i) {
    q[i] = v[i];
    GRASP_CHECK(v[i] >= model.lower()[i] && v[i] <= model.upper()[i], what, ": expected ", model.joints()[i].name,
                " within [", model.lower()[i], ", ", model.upper()[i], "] rad, got ", v[i]);
  }
  return q;
}

}  // namespace grasp::robot
