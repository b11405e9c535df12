// Paths of the project's own config files for the robot tests (source tree, not the shared folder).
#pragma once
#include <string>

namespace grasp::robot::testing {

inline std::string config_path(const std::string& relative) { return std::string(GRASP_SOURCE_DIR) + "/" + relative; }
inline std::string baxter_left_yaml() { return config_path("configs/robots/baxter_left.yaml"); }
inline std::string baxter_right_yaml() { return config_path("configs/robots/baxter_right.yaml"); }
inline std::string d435_yaml() { return config_path("configs/cameras/realsense_d435_640x480.yaml"); }

}  // namespace grasp::robot::testing
