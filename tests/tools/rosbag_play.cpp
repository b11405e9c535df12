// Test tool (ROS builds with librosbag): `rosbag play` for tests/rosnode. Debian ships librosbag's
// Player, the code behind `rosbag play`, but not the executable; the Player ends by shutting ROS down,
// so it runs in a process of its own, as `rosbag play` does.
//   rosbag_play BAG RATE   (ROS_MASTER_URI from the environment; waits for every topic's subscriber)
#include <cstdio>
#include <exception>
#include <string>

#include <ros/ros.h>
#include <rosbag/player.h>

int main(int argc, char** argv) {
  ros::init(argc, argv, "rosbag_play", ros::init_options::AnonymousName);
  if (argc != 3) {
    std::fprintf(stderr, "usage: rosbag_play BAG RATE\n");
    return 2;
  }
  try {
    rosbag::PlayerOptions o;
    o.bags = {argv[1]};
    o.time_scale = std::stod(argv[2]);
    o.quiet = true;
    o.wait_for_subscribers = true;
    rosbag::Player player(o);
    player.publish();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rosbag_play: %s\n", e.what());
    return 1;
  }
  return 0;
}
