// Fuzzes the `grasp fk --q` / `--seed` joint string (robot::parse_joint_vector against the Baxter left arm), then FK.
#include <cstdint>

#include "common/check.h"
#include "fuzz/fuzz_util.h"
#include "robot/robot_model.h"
#include "robot/text_parse.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace grasp;
  static const robot::RobotModel model = robot::RobotModel::load(GRASP_FUZZ_SOURCE_DIR "/configs/robots/baxter_left.yaml");
  try {
    const robot::JointVector q = robot::parse_joint_vector(model, fuzz::as_text(data, size), "--q");
    if (!model.within_limits(q)) fuzz::fail("--q: accepted a vector outside the joint limits");
    (void)model.fk(q);
  } catch (const Error&) {
  }
  return 0;
}
