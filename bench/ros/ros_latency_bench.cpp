// Per-frame latency of `grasp ros-node` through a real rosmaster on 127.0.0.1 (started here, free
// port): a Cornell RGB-D pair published as sensor_msgs/Image (rgb8 + 32FC1), timed until the node's
// grasp JointState arrives (manual time); counters: the node's own receive → publish latency and its
// network / plan shares, parsed from its status line. Run from the repository root.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <regex>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sensor_msgs/JointState.h>
#include <std_msgs/String.h>

#include "common/paths.h"
#include "support/ros_node_harness.h"
#include "support/ros_session.h"

namespace {

namespace fs = std::filesystem;
using namespace grasp::testing;

constexpr double kWaitS = 120;  // bound of every wait

struct Rig {
  Rig() {
    const fs::path rgb_file = grasp::shared_path("data/cornell/01/pcd0153r.png");
    const fs::path depth_file = grasp::shared_path("data/cornell/01/pcd0153d.tiff");
    const fs::path weights = grasp::shared_path("weights/ginnet_authors_epoch06.safetensors");
    for (const fs::path& f : {rgb_file, depth_file, weights})
      if (!fs::exists(f)) throw std::runtime_error(f.string() + " not found (set GRASP_SHARED_DIR)");
    RosSession& ros_session = RosSession::start("grasp_ros_latency_bench");
    dir = ros_session.dir();
    nh = std::make_unique<ros::NodeHandle>();
    status = std::make_unique<Inbox<std_msgs::String>>(*nh, "/bench/grasp/status");
    grasp = std::make_unique<Inbox<sensor_msgs::JointState>>(*nh, "/bench/grasp/joint_target/grasp");
    rgb_pub = nh->advertise<sensor_msgs::Image>("/bench/camera/color/image_raw", 4);
    depth_pub = nh->advertise<sensor_msgs::Image>("/bench/camera/aligned_depth_to_color/image_raw", 4);
    node = std::make_unique<NodeProcess>(
        ros_session, dir, "bench",
        std::vector<std::string>{"--checkpoint", weights.string(), "--crop", "center", "--robot", "configs/robots/baxter_left.yaml",
                                 "--camera", "configs/cameras/realsense_d435_640x480_metres.yaml"});
    if (!wait_until([&] {
          return !node->running() || (rgb_pub.getNumSubscribers() && depth_pub.getNumSubscribers() &&
                                      status->publishers() && grasp->publishers());
        }, kWaitS) || !node->running())
      throw std::runtime_error("grasp ros-node did not connect:\n" + node->log());
    cv::Mat bgr = cv::imread(rgb_file.string(), cv::IMREAD_COLOR), rgb;
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    colour = image_message(rgb, "rgb8", ros::Time(0));
    depth = image_message(cv::imread(depth_file.string(), cv::IMREAD_UNCHANGED), "32FC1", ros::Time(0));
  }
  ~Rig() {
    if (node) node->stop();
    grasp.reset();
    status.reset();
    rgb_pub.shutdown();
    depth_pub.shutdown();
    nh.reset();
  }

  fs::path dir;
  std::unique_ptr<ros::NodeHandle> nh;
  std::unique_ptr<Inbox<std_msgs::String>> status;
  std::unique_ptr<Inbox<sensor_msgs::JointState>> grasp;
  ros::Publisher rgb_pub, depth_pub;
  std::unique_ptr<NodeProcess> node;
  sensor_msgs::Image colour, depth;
  uint32_t next_stamp = 1700000000;
};

std::unique_ptr<Rig> g_rig;
std::string g_rig_error;

Rig* rig() {
  if (!g_rig && g_rig_error.empty()) {
    try {
      g_rig = std::make_unique<Rig>();
    } catch (const std::exception& e) {
      g_rig_error = e.what();
    }
  }
  return g_rig.get();
}

// "latency 123.4 ms (wait 0.1, decode 1.2, prepare 3.4, network 100.2, plan 5.6, publish 0.1)"
bool parse_latency(const std::string& line, double* latency, double* network, double* plan) {
  static const std::regex re(R"re(latency ([0-9.]+) ms \(wait [0-9.]+, decode [0-9.]+, prepare [0-9.]+, network ([0-9.]+), plan ([0-9.]+))re");
  std::smatch m;
  if (!std::regex_search(line, m, re)) return false;
  *latency = std::stod(m[1]), *network = std::stod(m[2]), *plan = std::stod(m[3]);
  return true;
}

void BM_RosNodeFrameRgb8Depth32F(benchmark::State& state) {
  Rig* r = rig();
  if (!r) return state.SkipWithError(g_rig_error.c_str());
  std::vector<double> node_ms, network_ms, plan_ms, arrival_ms;
  for (auto _ : state) {
    const size_t before = r->status->count(), grasps_before = r->grasp->count();
    sensor_msgs::Image c = r->colour, d = r->depth;
    c.header.stamp = d.header.stamp = ros::Time(r->next_stamp++, 0);
    const auto t0 = SteadyClock::now();
    r->rgb_pub.publish(c);
    r->depth_pub.publish(d);
    if (!r->status->wait_for(before + 1, kWaitS)) return state.SkipWithError("no status from the node in time");
    const std::string line = r->status->messages()[before].data;
    if (line.rfind("ok: ", 0) != 0) return state.SkipWithError(("the frame did not plan ok: " + line).c_str());
    if (!r->grasp->wait_for(grasps_before + 1, kWaitS)) return state.SkipWithError("no JointState in time");
    const double s = std::chrono::duration<double>(r->grasp->arrival(grasps_before) - t0).count();
    state.SetIterationTime(s);
    arrival_ms.push_back(1e3 * s);
    double lat = 0, net = 0, pl = 0;
    if (parse_latency(line, &lat, &net, &pl)) node_ms.push_back(lat), network_ms.push_back(net), plan_ms.push_back(pl);
  }
  const auto quantile = [](std::vector<double> v, double q) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, size_t(q * double(v.size() - 1) + 0.5))];
  };
  const auto median = [&](const std::vector<double>& v) { return quantile(v, 0.5); };
  state.counters["publish_to_jointstate_median_ms"] = median(arrival_ms);
  state.counters["publish_to_jointstate_p95_ms"] = quantile(arrival_ms, 0.95);
  state.counters["node_receive_to_publish_median_ms"] = median(node_ms);
  state.counters["node_receive_to_publish_p95_ms"] = quantile(node_ms, 0.95);
  state.counters["node_network_median_ms"] = median(network_ms);
  state.counters["node_plan_median_ms"] = median(plan_ms);
  state.counters["frames"] = double(arrival_ms.size());
}
BENCHMARK(BM_RosNodeFrameRgb8Depth32F)->UseManualTime()->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  g_rig.reset();
  RosSession::stop();
  benchmark::Shutdown();
  return g_rig_error.empty() ? 0 : 1;
}
