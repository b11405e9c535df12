// Test and benchmark helper (ROS builds only): a rosmaster of our own on 127.0.0.1 at a free port,
// started and stopped here, and this process as a ROS node of it (ros::init is once per process).
#pragma once
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>

#include <ros/ros.h>

#include "support/child_process.h"

namespace grasp::testing {

// A TCP port on 127.0.0.1 that nothing listens on now (bound to port 0, read back, released).
inline int free_loopback_port() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw std::runtime_error("free_loopback_port: socket() failed");
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof addr;
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
      getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
    close(fd);
    throw std::runtime_error("free_loopback_port: bind/getsockname failed");
  }
  const int port = ntohs(addr.sin_port);
  close(fd);
  return port;
}

// True when something accepts TCP connections on 127.0.0.1:port.
inline bool loopback_listening(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return false;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(static_cast<uint16_t>(port));
  const bool ok = connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0;
  close(fd);
  return ok;
}

class RosSession {
 public:
  // Starts `rosmaster --core -p PORT` (ROS_IP=127.0.0.1, logs under a fresh folder), waits for it at most
  // timeout_s, then makes this process the node `name` of it with two spinner threads. Throws
  // std::runtime_error naming what failed (rosmaster missing, not answering in time).
  static RosSession& start(const std::string& name, double timeout_s = 30) {
    if (!instance()) instance().reset(new RosSession(name, timeout_s));
    return *instance();
  }
  static RosSession* get() { return instance().get(); }
  // ros::shutdown, master stopped (SIGINT, at most 10 s, then SIGKILL), folder removed. Idempotent.
  static void stop() { instance().reset(); }

  ~RosSession() {
    spinner_.reset();
    if (ros::isInitialized()) ros::shutdown();
    if (master_) master_->stop(SIGINT, 10);
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }

  const std::string& master_uri() const { return uri_; }
  int port() const { return port_; }
  const std::filesystem::path& dir() const { return dir_; }
  bool master_running() { return master_ && master_->running(); }

  // The master killed (SIGKILL: no goodbye to the nodes), as a robot cell's master crash.
  void kill_master() {
    if (master_) master_->stop(SIGKILL, 10);
    master_.reset();
  }
  // A new master on the same port (it knows no node); false when it does not listen within timeout_s.
  bool restart_master(double timeout_s = 30) {
    kill_master();
    master_ = spawn_master();
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (master_->running() && !loopback_listening(port_) && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return master_->running() && loopback_listening(port_) && ros::master::check();
  }

  // The environment a node started by the test needs to find the master on loopback.
  std::map<std::string, std::string> node_env() const {
    return {{"ROS_MASTER_URI", uri_}, {"ROS_IP", "127.0.0.1"}, {"ROS_HOME", dir_.string()},
            {"ROS_LOG_DIR", (dir_ / "log").string()}};
  }

 private:
  static std::unique_ptr<RosSession>& instance() {
    static std::unique_ptr<RosSession> s;
    return s;
  }

  RosSession(const std::string& name, double timeout_s) {
    if (access("/usr/bin/rosmaster", X_OK) != 0)
      throw std::runtime_error("/usr/bin/rosmaster not found (Debian python3-rosmaster; scripts/setup.sh installs it)");
    dir_ = std::filesystem::temp_directory_path() / ("grasp_ros_" + std::to_string(getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_ / "log");
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    // The port is free when chosen; another process could take it before rosmaster binds: then retry.
    for (int attempt = 0; attempt < 5 && !master_; ++attempt) {
      port_ = free_loopback_port();
      uri_ = "http://127.0.0.1:" + std::to_string(port_) + "/";
      auto m = spawn_master();
      while (m->running() && !loopback_listening(port_) && std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      if (m->running() && loopback_listening(port_)) master_ = std::move(m);
      if (std::chrono::steady_clock::now() >= deadline) break;
    }
    if (!master_) throw std::runtime_error("rosmaster did not listen on 127.0.0.1 within the time limit (see " +
                                           (dir_ / "rosmaster.err").string() + ")");
    ros::M_string remap{{"__master", uri_}, {"__ip", "127.0.0.1"}};
    ros::init(remap, name, ros::init_options::NoSigintHandler | ros::init_options::AnonymousName);
    while (!ros::master::check()) {
      if (std::chrono::steady_clock::now() >= deadline)
        throw std::runtime_error("rosmaster at " + uri_ + " does not answer getPid within the time limit");
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ros::start();
    spinner_ = std::make_unique<ros::AsyncSpinner>(2);
    spinner_->start();
  }

  std::unique_ptr<ChildProcess> spawn_master() const {
    return std::make_unique<ChildProcess>(
        std::vector<std::string>{"/usr/bin/rosmaster", "--core", "-p", std::to_string(port_), "-w", "3"},
        std::map<std::string, std::string>{{"ROS_IP", "127.0.0.1"},
                                           {"ROS_MASTER_URI", uri_},
                                           {"ROS_HOME", dir_.string()},
                                           {"ROS_LOG_DIR", (dir_ / "log").string()}},
        dir_ / "rosmaster.out", dir_ / "rosmaster.err");
  }

  std::filesystem::path dir_;
  std::string uri_;
  int port_ = 0;
  std::unique_ptr<ChildProcess> master_;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
};

}  // namespace grasp::testing
