// Eye-to-hand calibration through cv::calibrateHandEye.
#include "robot/hand_eye.h"

#include <opencv2/calib3d.hpp>

#include "common/check.h"

namespace grasp::robot {
namespace {

void split(const Eigen::Isometry3d& T, cv::Mat& R, cv::Mat& t) {
  R = cv::Mat(3, 3, CV_64F);
  t = cv::Mat(3, 1, CV_64F);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R.at<double>(r, c) = T.linear()(r, c);
    t.at<double>(r) = T.translation()[r];
  }
}

cv::HandEyeCalibrationMethod to_cv(HandEyeMethod m) {
  switch (m) {
    case HandEyeMethod::kTsai: return cv::CALIB_HAND_EYE_TSAI;
    case HandEyeMethod::kPark: return cv::CALIB_HAND_EYE_PARK;
    case HandEyeMethod::kHoraud: return cv::CALIB_HAND_EYE_HORAUD;
    case HandEyeMethod::kAndreff: return cv::CALIB_HAND_EYE_ANDREFF;
    case HandEyeMethod::kDaniilidis: return cv::CALIB_HAND_EYE_DANIILIDIS;
  }
  return cv::CALIB_HAND_EYE_TSAI;
}

}  // namespace

Eigen::Isometry3d calibrate_eye_to_hand(const std::vector<Eigen::Isometry3d>& T_base_gripper,
                                        const std::vector<Eigen::Isometry3d>& T_camera_target, HandEyeMethod method) {
  GRASP_CHECK(T_base_gripper.size() == T_camera_target.size(), "hand-eye: expected as many target poses as gripper poses (",
              T_base_gripper.size(), "), got ", T_camera_target.size());
  GRASP_CHECK(T_base_gripper.size() >= 3, "hand-eye: expected at least 3 pose pairs, got ", T_base_gripper.size());
  std::vector<cv::Mat> R_g, t_g, R_t, t_t;
  for (size_t i = 0; i < T_base_gripper.size(); ++i) {
    cv::Mat R, t;
    split(T_base_gripper[i].inverse(), R, t);  // eye-to-hand: base → gripper in the "gripper2base" slot
    R_g.push_back(R);
    t_g.push_back(t);
    split(T_camera_target[i], R, t);
    R_t.push_back(R);
    t_t.push_back(t);
  }
  cv::Mat R_out, t_out;
  cv::calibrateHandEye(R_g, t_g, R_t, t_t, R_out, t_out, to_cv(method));
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) X.linear()(r, c) = R_out.at<double>(r, c);
    X.translation()[r] = t_out.at<double>(r);
  }
  return X;
}

}  // namespace grasp::robot
