// The message headers the build regenerates for C++20 (build/generated) are the packaged messages: the
// same MD5 sums and type names as the headers Debian installs under /usr/include, so the node talks to
// any ROS 1 peer (camera driver, Baxter) as the packaged headers would.
#include <gtest/gtest.h>

#include <filesystem>
#include <regex>

#include <geometry_msgs/PoseStamped.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Header.h>
#include <std_msgs/String.h>
#include <std_srvs/Trigger.h>

#include "support/cli_run.h"

namespace {

namespace fs = std::filesystem;

// The MD5 sum written in an installed message header (its MD5Sum trait's value()).
std::string installed_md5(const std::string& header) {
  const std::string text = grasp::testing::slurp(fs::path("/usr/include") / header);
  static const std::regex re(R"re(struct MD5Sum[^{]*\{\s*static const char\* value\(\)\s*\{\s*return "([0-9a-f]{32})")re");
  std::smatch m;
  return std::regex_search(text, m, re) ? m[1].str() : "";
}

template <class M>
void expect_same(const std::string& header, const std::string& type) {
  const std::string want = installed_md5(header);
  ASSERT_EQ(want.size(), 32u) << "no MD5 sum found in /usr/include/" << header;
  EXPECT_EQ(std::string(ros::message_traits::MD5Sum<M>::value()), want) << header;
  EXPECT_EQ(std::string(ros::message_traits::DataType<M>::value()), type) << header;
}

TEST(RosMessages, RegeneratedHeadersHaveTheInstalledMd5Sums) {
  expect_same<std_msgs::Header>("std_msgs/Header.h", "std_msgs/Header");
  expect_same<std_msgs::String>("std_msgs/String.h", "std_msgs/String");
  expect_same<sensor_msgs::Image>("sensor_msgs/Image.h", "sensor_msgs/Image");
  expect_same<sensor_msgs::JointState>("sensor_msgs/JointState.h", "sensor_msgs/JointState");
  expect_same<geometry_msgs::PoseStamped>("geometry_msgs/PoseStamped.h", "geometry_msgs/PoseStamped");
  expect_same<std_srvs::TriggerRequest>("std_srvs/TriggerRequest.h", "std_srvs/TriggerRequest");
  expect_same<std_srvs::TriggerResponse>("std_srvs/TriggerResponse.h", "std_srvs/TriggerResponse");
  const std::string srv = grasp::testing::slurp("/usr/include/std_srvs/Trigger.h");
  EXPECT_NE(srv.find(ros::service_traits::MD5Sum<std_srvs::Trigger>::value()), std::string::npos);
}

}  // namespace
