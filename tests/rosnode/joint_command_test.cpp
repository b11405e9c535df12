// baxter_core_msgs/JointCommand as generated from src/rosnode/msg: its MD5 sum recomputed here by
// genmsg's rule from the .msg text, its type name and mode constants, its wire round trip, and the
// node's messages for a plan (JointState, JointCommand, PoseStamped).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include <baxter_core_msgs/JointCommand.h>
#include <ros/serialization.h>

#include "robot/pose_math.h"
#include "robot/robot_model.h"
#include "rosnode/messages.h"
#include "rosnode/node_config.h"
#include "support/cli_run.h"

namespace {

namespace fs = std::filesystem;
using grasp::testing::run_command;
using grasp::testing::Scratch;

std::string trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t\r"), b = s.find_last_not_of(" \t\r");
  return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}

// genmsg's MD5 text (genmsg/gentools.py compute_md5_text) for a message of built-in types only: the
// constants "TYPE NAME=VALUE" first, then the fields "TYPE NAME", in file order, comments and blank
// lines dropped, whitespace between type and name collapsed, joined by newlines (no newline at the end).
std::string md5_text(const fs::path& msg_file) {
  std::ifstream in(msg_file);
  std::vector<std::string> constants, fields;
  for (std::string line; std::getline(in, line);) {
    line = trim(line.substr(0, line.find('#')));
    if (line.empty()) continue;
    std::istringstream words(line);
    std::string type, rest;
    words >> type;
    std::getline(words, rest);
    rest = trim(rest);
    if (const size_t eq = rest.find('='); eq != std::string::npos)
      constants.push_back(type + " " + trim(rest.substr(0, eq)) + "=" + trim(rest.substr(eq + 1)));
    else
      fields.push_back(type + " " + rest);
  }
  std::string text;
  for (const auto* list : {&constants, &fields})
    for (const std::string& l : *list) text += (text.empty() ? "" : "\n") + l;
  return text;
}

TEST(JointCommandMsg, Md5SumIsGenmsgsOverTheDefinitionWithItsConstants) {
  const fs::path msg = fs::path(GRASP_SOURCE_DIR) / "src/rosnode/msg/JointCommand.msg";
  const std::string text = md5_text(msg);
  EXPECT_EQ(text,
            "int32 POSITION_MODE=1\nint32 VELOCITY_MODE=2\nint32 TORQUE_MODE=3\nint32 RAW_POSITION_MODE=4\n"
            "int32 mode\nfloat64[] command\nstring[] names");
  Scratch s("jc_md5");
  { std::ofstream(s.dir / "text") << text; }
  const auto r = run_command(s, "md5sum " + (s.dir / "text").string());
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string md5 = r.out.substr(0, 32);
  using Traits = ros::message_traits::MD5Sum<baxter_core_msgs::JointCommand>;
  EXPECT_EQ(std::string(Traits::value()), md5);
  // The sum baxter_core_msgs (RethinkRobotics/baxter_common) itself generates: what the robot checks.
  EXPECT_EQ(md5, "19bfec8434dd568ab3c633d187c36f2e");
  EXPECT_EQ(std::string(ros::message_traits::DataType<baxter_core_msgs::JointCommand>::value()),
            "baxter_core_msgs/JointCommand");
  EXPECT_EQ(int(baxter_core_msgs::JointCommand::POSITION_MODE), 1);
  EXPECT_EQ(int(baxter_core_msgs::JointCommand::VELOCITY_MODE), 2);
  EXPECT_EQ(int(baxter_core_msgs::JointCommand::TORQUE_MODE), 3);
  EXPECT_EQ(int(baxter_core_msgs::JointCommand::RAW_POSITION_MODE), 4);
}

TEST(JointCommandMsg, SerialisesAsInt32ThenFloat64ArrayThenStringArray) {
  baxter_core_msgs::JointCommand m;
  m.mode = 1;
  m.command = {0.5, -1.25};
  m.names = {"left_s0", "left_s1"};
  const uint32_t n = ros::serialization::serializationLength(m);
  // int32 + (uint32 length + 2 doubles) + (uint32 length + 2 x (uint32 length + 7 chars)).
  EXPECT_EQ(n, 4u + 4u + 16u + 4u + 2u * (4u + 7u));
  std::vector<uint8_t> buf(n);
  ros::serialization::OStream out(buf.data(), n);
  ros::serialization::serialize(out, m);
  int32_t mode = 0;
  std::memcpy(&mode, buf.data(), 4);
  EXPECT_EQ(mode, 1);
  baxter_core_msgs::JointCommand back;
  ros::serialization::IStream in(buf.data(), n);
  ros::serialization::deserialize(in, back);
  EXPECT_EQ(back.mode, m.mode);
  EXPECT_EQ(back.command, m.command);
  EXPECT_EQ(back.names, m.names);
}

TEST(RosNodeMessages, JointTargetsAndPoseCarryThePlanExactly) {
  using namespace grasp;
  const robot::RobotModel model =
      robot::RobotModel::load((fs::path(GRASP_SOURCE_DIR) / "configs/robots/baxter_left.yaml").string());
  robot::PlanResult plan;
  plan.joint_names = model.joint_names();
  plan.grasp.reachable = true;
  plan.grasp.ik.q = model.neutral();
  plan.grasp.ik.q[3] = 0.123456789012345;
  std_msgs::Header h;
  h.stamp = ros::Time(1700000000, 123456789);
  h.frame_id = "base";
  const sensor_msgs::JointState js = rosnode::joint_state_message(plan, plan.grasp, h);
  EXPECT_EQ(js.name, model.joint_names());
  ASSERT_EQ(js.position.size(), size_t(model.dof()));
  for (int i = 0; i < model.dof(); ++i) EXPECT_EQ(js.position[i], plan.grasp.ik.q[i]);
  EXPECT_TRUE(js.velocity.empty() && js.effort.empty());
  EXPECT_EQ(js.header.stamp, h.stamp);
  const baxter_core_msgs::JointCommand jc = rosnode::joint_command_message(plan, plan.grasp);
  EXPECT_EQ(jc.mode, baxter_core_msgs::JointCommand::POSITION_MODE);
  EXPECT_EQ(jc.names, model.joint_names());
  EXPECT_EQ(jc.command, js.position);
  // An unreachable target never becomes a message.
  plan.pregrasp.reachable = false;
  EXPECT_THROW(rosnode::joint_state_message(plan, plan.pregrasp, h), grasp::Error);
  EXPECT_THROW(rosnode::joint_command_message(plan, plan.pregrasp), grasp::Error);

  const Eigen::Isometry3d T = model.fk(model.neutral());
  const geometry_msgs::PoseStamped p = rosnode::pose_message(T, h);
  EXPECT_EQ(p.header.frame_id, "base");
  EXPECT_EQ(p.pose.position.x, T.translation().x());
  EXPECT_EQ(p.pose.position.z, T.translation().z());
  const auto q = robot::quaternion_xyzw(T.linear());
  EXPECT_EQ(p.pose.orientation.x, q[0]);
  EXPECT_EQ(p.pose.orientation.w, q[3]);
  EXPECT_NEAR(std::hypot(std::hypot(p.pose.orientation.x, p.pose.orientation.y),
                         std::hypot(p.pose.orientation.z, p.pose.orientation.w)),
              1.0, 1e-12);
}

TEST(RosNodeMessages, DefaultCommandTopicFollowsTheArm) {
  using namespace grasp;
  const auto left = robot::RobotModel::load((fs::path(GRASP_SOURCE_DIR) / "configs/robots/baxter_left.yaml").string());
  EXPECT_EQ(rosnode::default_command_topic(left), "robot/limb/left/joint_command");
  const fs::path right_yaml = fs::path(GRASP_SOURCE_DIR) / "configs/robots/baxter_right.yaml";
  if (fs::exists(right_yaml)) {
    EXPECT_EQ(rosnode::default_command_topic(robot::RobotModel::load(right_yaml.string())),
              "robot/limb/right/joint_command");
  }
}

}  // namespace
