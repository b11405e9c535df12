// Fuzzes the `grasp ik --pose x,y,z,qx,qy,qz,qw` string: parse_number_list with 7 numbers, then pose_from_xyz_quat.
#include <cstdint>

#include "common/check.h"
#include "fuzz/fuzz_util.h"
#include "robot/pose_math.h"
#include "robot/text_parse.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace grasp;
  try {
    const auto v = robot::parse_number_list(fuzz::as_text(data, size), 7, "--pose");
    if (v.size() != 7) fuzz::fail("--pose: not 7 numbers");
    const Eigen::Isometry3d T = robot::pose_from_xyz_quat({v[0], v[1], v[2]}, {v[3], v[4], v[5], v[6]});
    if (!T.matrix().allFinite()) fuzz::fail("--pose: non-finite transform from finite numbers");
  } catch (const Error&) {
  }
  return 0;
}
