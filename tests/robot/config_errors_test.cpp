// Robot and camera YAML validation: errors name the file and the offending key.
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <sstream>

#include "common/check.h"
#include "robot/camera.h"
#include "robot/robot_model.h"
#include "test_paths.h"
#include "support/error_of.h"

namespace grasp::robot {
namespace {

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

using grasp::testing::error_of;

std::string replace_once(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "fixture text not found: " << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

class RobotYamlErrors : public ::testing::Test {
 protected:
  std::string good = read_text(testing::baxter_left_yaml());
  std::string load_error(const std::string& text) {
    return error_of([&] { RobotModel::from_yaml_string(text, "bad_robot.yaml"); });
  }
};

TEST_F(RobotYamlErrors, GoodFileLoads) {
  ASSERT_FALSE(good.empty());
  EXPECT_EQ(load_error(good), "");
}

TEST_F(RobotYamlErrors, MissingFileNamesThePath) {
  const std::string msg = error_of([] { RobotModel::load("/nonexistent/robot.yaml"); });
  EXPECT_NE(msg.find("/nonexistent/robot.yaml"), std::string::npos) << msg;
}

TEST_F(RobotYamlErrors, MissingKeyNamesFileAndKey) {
  const std::string msg = load_error(replace_once(good, "lower: -2.147, ", ""));
  EXPECT_NE(msg.find("bad_robot.yaml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("joints[1].lower"), std::string::npos) << msg;
}

TEST_F(RobotYamlErrors, NonNumberNamesKeyAndLine) {
  const std::string msg = load_error(replace_once(good, "upper: 2.618", "upper: lots"));
  EXPECT_NE(msg.find("joints[3].upper"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'lots'"), std::string::npos) << msg;
  EXPECT_TRUE(std::regex_search(msg, std::regex("line [0-9]+"))) << msg;
}

TEST_F(RobotYamlErrors, InvertedLimits) {
  const std::string msg = load_error(replace_once(good, "lower: -0.05, upper: 2.618", "lower: 2.7, upper: 2.618"));
  EXPECT_NE(msg.find("joints[3].upper"), std::string::npos) << msg;
  EXPECT_NE(msg.find("expected upper > lower"), std::string::npos) << msg;
}

TEST_F(RobotYamlErrors, WrongVectorLength) {
  const std::string msg = load_error(replace_once(good, "axis: [0, 0, 1]", "axis: [0, 1]"));
  EXPECT_NE(msg.find("joints[0].axis"), std::string::npos) << msg;
  EXPECT_NE(msg.find("expected 3 numbers, got 2"), std::string::npos) << msg;
}

TEST_F(RobotYamlErrors, UnknownToolFrame) {
  const std::string msg = load_error(replace_once(good, "tool_frame: left_gripper", "tool_frame: left_thumb"));
  EXPECT_NE(msg.find("tool_frame"), std::string::npos) << msg;
  EXPECT_NE(msg.find("left_thumb"), std::string::npos) << msg;
}

TEST_F(RobotYamlErrors, NeutralOutsideLimits) {
  const std::string msg = load_error(replace_once(good, "neutral: [0.0, -0.55,", "neutral: [0.0, -2.55,"));
  EXPECT_NE(msg.find("neutral"), std::string::npos) << msg;
  EXPECT_NE(msg.find("left_s1"), std::string::npos) << msg;
}

TEST_F(RobotYamlErrors, GripperRange) {
  const std::string msg = load_error(replace_once(good, "max_opening_m: 0.058", "max_opening_m: 0.01"));
  EXPECT_NE(msg.find("gripper.max_opening_m"), std::string::npos) << msg;
}

TEST_F(RobotYamlErrors, DuplicateJointName) {
  const std::string msg = load_error(replace_once(good, "name: left_s1,", "name: left_s0,"));
  EXPECT_NE(msg.find("joints[1].name"), std::string::npos) << msg;
}

TEST_F(RobotYamlErrors, NotYaml) {
  const std::string msg = load_error("joints: [1, 2\n  bad: {");
  EXPECT_NE(msg.find("bad_robot.yaml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("parse error"), std::string::npos) << msg;
}

class CameraYamlErrors : public ::testing::Test {
 protected:
  std::string good = read_text(testing::d435_yaml());
  std::string load_error(const std::string& text) {
    return error_of([&] { Camera::from_yaml_string(text, "bad_camera.yaml"); });
  }
};

TEST_F(CameraYamlErrors, GoodFileLoadsWithTheD435Defaults) {
  const Camera c = Camera::load(testing::d435_yaml());
  EXPECT_EQ(c.width, 640);
  EXPECT_EQ(c.height, 480);
  EXPECT_DOUBLE_EQ(c.fx, 615.0);
  EXPECT_DOUBLE_EQ(c.cy, 240.0);
  EXPECT_DOUBLE_EQ(c.depth_scale, 0.001);
  EXPECT_NEAR(c.T_base_camera.linear().determinant(), 1.0, 1e-12);
  EXPECT_EQ(Camera::load(testing::config_path("configs/cameras/realsense_d435_640x480_metres.yaml")).depth_scale, 1.0);
}

TEST_F(CameraYamlErrors, MissingIntrinsic) {
  const std::string msg = load_error(replace_once(good, "fy: 615.0", ""));
  EXPECT_NE(msg.find("bad_camera.yaml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'fy'"), std::string::npos) << msg;
}

TEST_F(CameraYamlErrors, NonPositiveDepthScale) {
  const std::string msg = load_error(replace_once(good, "depth_scale: 0.001", "depth_scale: 0"));
  EXPECT_NE(msg.find("depth_scale"), std::string::npos) << msg;
}

TEST_F(CameraYamlErrors, TransformNeedsSixteenNumbers) {
  const std::string msg = load_error(replace_once(good, " 0.0,  0.0,  0.0, 1.0]", " 0.0,  0.0,  0.0]"));
  EXPECT_NE(msg.find("T_base_camera"), std::string::npos) << msg;
  EXPECT_NE(msg.find("expected 16 numbers, got 15"), std::string::npos) << msg;
}

TEST_F(CameraYamlErrors, TransformMustBeARotation) {
  const std::string msg = load_error(replace_once(good, "[ 0.0, -1.0,  0.0, 0.65,", "[ 0.0, -2.0,  0.0, 0.65,"));
  EXPECT_NE(msg.find("T_base_camera"), std::string::npos) << msg;
  EXPECT_NE(msg.find("rotation"), std::string::npos) << msg;
}

TEST(CameraModel, BackProjectsWithThePinholeModel) {
  const Camera c = Camera::load(testing::d435_yaml());
  const Eigen::Vector3d p = c.back_project(320.0 + 61.5, 240.0 - 123.0, 2.0);
  EXPECT_NEAR(p.x(), 0.2, 1e-12);
  EXPECT_NEAR(p.y(), -0.4, 1e-12);
  EXPECT_NEAR(p.z(), 2.0, 1e-12);
  // The nominal mount looks straight down: the optical axis is −Z of the base.
  EXPECT_LT((c.T_base_camera.linear().col(2) - Eigen::Vector3d(0, 0, -1)).norm(), 1e-12);
}

}  // namespace
}  // namespace grasp::robot
