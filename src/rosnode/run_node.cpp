// run_ros_node: the flags checked, ros::init, wait for the master, the ~private parameters, spin the
// callbacks on two threads, plan until shutdown.
#include <chrono>
#include <csignal>
#include <cstdio>
#include <thread>

#include <ros/ros.h>

#include "common/check.h"
#include "rosnode/grasp_node.h"
#include "rosnode/node_config.h"
#include "rosnode/parameters.h"

namespace grasp::rosnode {
namespace {

volatile std::sig_atomic_t g_stop = 0;

// SIGINT and SIGTERM: what roscpp's own SIGINT handler does (a flag its shutdown thread reads).
void on_signal(int) {
  g_stop = 1;
  ros::requestShutdown();
}

}  // namespace

int run_ros_node(NodeSettings settings) {
  // A node's log is read while it runs (roslaunch's log files, a terminal through tee): one line at a time.
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  // What the command line gives is checked (and the model loaded) before ROS starts: a bad flag fails at once.
  const NodeConfig early = make_config(settings, /*need_all=*/false);
  ros::init(settings.remappings, settings.name, ros::init_options::NoSigintHandler);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  if (!ros::master::check()) {
    std::fprintf(stderr, "ros-node: waiting for the ROS master at %s (ROS_MASTER_URI)\n", ros::master::getURI().c_str());
    while (!g_stop && !ros::master::check()) std::this_thread::sleep_for(std::chrono::milliseconds(200));
    if (g_stop) return kExitOk;
  }
  {
    ros::NodeHandle nh;  // ros::start: registers with the master
    NodeConfig config;
    try {
      read_parameters(ros::NodeHandle("~"), settings);
      config = make_config(settings, /*need_all=*/true, &early);
    } catch (...) {
      ros::shutdown();
      throw;
    }
    GraspNode node(std::move(config), nh);
    ros::AsyncSpinner spinner(2);  // image callbacks keep synchronising while a trigger call waits for its plan
    spinner.start();
    node.run();
    spinner.stop();
    // rosconsole is shut down with ROS by now: plain stdout.
    std::printf("ros-node: shut down after %s\n", node.summary().c_str());
  }
  ros::shutdown();
  return kExitOk;
}

}  // namespace grasp::rosnode
