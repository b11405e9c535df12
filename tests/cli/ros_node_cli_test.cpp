// `grasp ros-node`'s command line, with or without ROS in the build: usage errors exit 1 (stray
// arguments that are not NAME:=VALUE remappings, --rate with --on-trigger), bad files exit 2 before any
// ROS traffic, and a build without roscpp says so in one line.
#include <gtest/gtest.h>

#include <algorithm>

#include "support/cli_run.h"

namespace {

using grasp::testing::CliRun;
using grasp::testing::run_grasp;
using grasp::testing::Scratch;

std::string base_args() {
  const std::string src = GRASP_SOURCE_DIR;
  return " --checkpoint " + src + "/models/ginnet_cornell75.safetensors --robot " + src +
         "/configs/robots/baxter_left.yaml --camera " + src + "/configs/cameras/realsense_d435_640x480.yaml";
}

size_t lines(const std::string& s) { return size_t(std::count(s.begin(), s.end(), '\n')); }

TEST(RosNodeCli, HelpNamesTheModesAndTopics) {
  Scratch s("rosnode_help");
  const CliRun r = run_grasp(s, "ros-node --help");
  EXPECT_EQ(r.code, 0) << r.err;
  for (const char* what : {"--rate", "--on-trigger", "--rgb-topic", "--depth-topic", "--slop-s", "--command",
                           "grasp/joint_target/pregrasp", "grasp/status", "NAME:=VALUE"})
    EXPECT_NE(r.out.find(what), std::string::npos) << what << "\n" << r.out;
}

TEST(RosNodeCli, UsageErrorsExitOne) {
  Scratch s("rosnode_usage");
  CliRun r = run_grasp(s, "ros-node" + base_args() + " --rate 2 --on-trigger");
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("excludes"), std::string::npos) << r.err;
  r = run_grasp(s, "ros-node" + base_args() + " stray");
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("NAME:=VALUE, got 'stray'"), std::string::npos) << r.err;
  r = run_grasp(s, "ros-node" + base_args() + " --rgb-topc /x");
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("'--rgb-topc'"), std::string::npos) << r.err;
}

TEST(RosNodeCli, BadValuesExitTwoInOneLine) {
  Scratch s("rosnode_bad");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {" --command both", "--command"},
      {" --slop-s -1", "--slop-s"},
      {" --rate -3", "--rate"},
      {" --trigger-timeout-s 0", "--trigger-timeout-s"},
  };
  for (const auto& [extra, what] : cases) {
    const CliRun r = run_grasp(s, "ros-node" + base_args() + extra + " __ns:=/never_started");
    EXPECT_EQ(r.code, 2) << extra << ": " << r.err;
    EXPECT_EQ(lines(r.err), 1u) << r.err;
#if GRASP_TESTS_HAVE_ROS
    EXPECT_NE(r.err.find(what), std::string::npos) << extra << ": " << r.err;
#else
    EXPECT_NE(r.err.find("built without ROS"), std::string::npos) << r.err;
#endif
  }
  const CliRun r = run_grasp(s, "ros-node --checkpoint /no/such.safetensors --robot x.yaml --camera y.yaml");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_EQ(lines(r.err), 1u) << r.err;
}

}  // namespace
