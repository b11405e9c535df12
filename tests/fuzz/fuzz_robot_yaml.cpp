// Fuzzes the robot description YAML (RobotModel::from_yaml_string), then FK of every tip frame at the neutral pose.
#include <cstdint>

#include "common/check.h"
#include "fuzz/fuzz_util.h"
#include "robot/robot_model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace grasp;
  try {
    const robot::RobotModel model = robot::RobotModel::from_yaml_string(fuzz::as_text(data, size), "fuzz_robot.yaml");
    if (!model.within_limits(model.neutral())) fuzz::fail("neutral pose outside the joint limits");
    for (const auto& frame : model.tip_frame_names()) (void)model.fk(model.neutral(), frame);
    (void)model.fk(model.mid_range());
  } catch (const Error&) {
  }
  return 0;
}
