// Eye-to-hand calibration (static camera, target on the gripper) with OpenCV calibrateHandEye.
#pragma once
#include <Eigen/Geometry>
#include <vector>

namespace grasp::robot {

enum class HandEyeMethod { kTsai, kPark, kHoraud, kAndreff, kDaniilidis };

// T_base_camera from N >= 3 pose pairs: T_base_gripper[i] (robot FK of the tool frame) and
// T_camera_target[i] (target pose seen by the camera, e.g. from solvePnP). The usual eye-to-hand use
// of calibrateHandEye: the inverses base→gripper go in as "gripper2base", "cam2gripper" comes out
// as camera→base. The motions need non-parallel rotation axes. Default Park: Tsai's tan(angle/2)
// rotation parameter is singular for a camera→base rotation near 180°, common for a camera looking down.
Eigen::Isometry3d calibrate_eye_to_hand(const std::vector<Eigen::Isometry3d>& T_base_gripper,
                                        const std::vector<Eigen::Isometry3d>& T_camera_target,
                                        HandEyeMethod method = HandEyeMethod::kPark);

}  // namespace grasp::robot
