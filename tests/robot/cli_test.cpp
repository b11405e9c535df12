// Runs the `grasp` binary: fk / ik / plan / ik-bench JSON output and one-line errors.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "robot/camera.h"
#include "robot/pose_math.h"
#include "robot/robot_model.h"
#include "support/cli_run.h"
#include "test_paths.h"

namespace grasp::robot {
namespace {

namespace fs = std::filesystem;

using ::grasp::testing::CliRun;
using ::grasp::testing::slurp;

class GraspCli : public ::testing::Test {
 protected:
  CliRun run(const std::string& args) { return ::grasp::testing::run_grasp(scratch_, args); }
  std::string robot() const { return testing::baxter_left_yaml(); }
  ::grasp::testing::Scratch scratch_{std::string("robot_cli_") +
                                     ::testing::UnitTest::GetInstance()->current_test_info()->name()};
  const fs::path& dir_ = scratch_.dir;
};

TEST_F(GraspCli, FkJsonMatchesGolden) {
  const CliRun r = run("fk --robot " + robot() + " --q \"0,-0.55,0,0.75,0,1.26,0\" --frame left_hand --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["frame"], "left_hand");
  const double golden_p[3] = {0.633928, 0.828931, 0.219351}, golden_q[4] = {-0.382097, 0.922462, 0.021189, 0.051155};
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(j["position"][i].get<double>(), golden_p[i], 1e-6);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(j["quaternion_xyzw"][i].get<double>(), golden_q[i], 1e-6);
}

TEST_F(GraspCli, FkDefaultsToTheToolFrameAndRejectsBadInput) {
  const CliRun r = run("fk --robot " + robot() + " --q 0,0,0,0,0,0,0 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["frame"], "left_gripper");
  const CliRun bad = run("fk --robot " + robot() + " --q 0,0,0");
  EXPECT_EQ(bad.code, 2);  // bad input
  EXPECT_NE(bad.err.find("expected 7"), std::string::npos) << bad.err;
  const CliRun limits = run("fk --robot " + robot() + " --q 0,0,0,-1,0,0,0");  // e1 below -0.05
  EXPECT_EQ(limits.code, 2);
  EXPECT_NE(limits.err.find("left_e1"), std::string::npos) << limits.err;
}

TEST_F(GraspCli, IkJsonSolvesAnFkPose) {
  const RobotModel model = RobotModel::load(robot());
  JointVector q(7);
  q << 0.3, -0.4, -0.5, 1.2, 0.6, 0.9, -1.0;
  const Eigen::Isometry3d T = model.fk(q);
  const auto quat = quaternion_xyzw(T.linear());
  std::ostringstream pose;
  pose.precision(17);
  pose << T.translation().x() << "," << T.translation().y() << "," << T.translation().z() << "," << quat[0] << "," << quat[1]
       << "," << quat[2] << "," << quat[3];
  const CliRun r = run("ik --robot " + robot() + " --pose " + pose.str() + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["success"].get<bool>());
  for (const char* k : {"position_error_m", "orientation_error_rad", "iterations", "time_ms"}) EXPECT_TRUE(j.contains(k)) << k;
  JointVector sol(7);
  int i = 0;
  for (const auto& name : model.joint_names()) sol[i++] = j["joints"][name].get<double>();
  EXPECT_TRUE(model.within_limits(sol));
  EXPECT_LT((model.fk(sol).translation() - T.translation()).norm(), 1e-5);
  EXPECT_LE(j["position_error_m"].get<double>(), 1e-5);
}

TEST_F(GraspCli, IkUnreachableExitsNonZeroWithOneLine) {
  const CliRun r = run("ik --robot " + robot() + " --pose 2.5,0,0,0,0,0,1 --budget-ms 2 --json");
  EXPECT_EQ(r.code, 3);  // a runtime failure: the target cannot be reached
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_FALSE(j["success"].get<bool>());
  EXPECT_TRUE(j["joints"].is_null());
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

// A flat float32 depth TIFF at `depth_m`, seen by a straight-down camera YAML written next to it.
std::string write_scene(const fs::path& dir, double depth_m) {
  const cv::Mat depth(480, 640, CV_32F, cv::Scalar(depth_m));
  const std::string path = (dir / "depth.tiff").string();
  EXPECT_TRUE(cv::imwrite(path, depth));
  return path;
}

TEST_F(GraspCli, PlanWritesTheJsonForAReachableGrasp) {
  // With the metres D435 config (camera at z 0.95 looking down), depth 1.05 puts the grasp at z = −0.10.
  const std::string depth = write_scene(dir_, 1.05);
  const std::string camera = testing::config_path("configs/cameras/realsense_d435_640x480_metres.yaml");
  const fs::path json = dir_ / "plan.json";
  const CliRun r = run("plan --robot " + robot() + " --camera " + camera + " --grasp 320,240,22.918311805232928,25 --depth " + depth +
                    " --json " + json.string());
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const auto j = nlohmann::json::parse(slurp(json));
  EXPECT_TRUE(j["success"].get<bool>());
  EXPECT_NEAR(j["target_pose"]["position"][0].get<double>(), 0.65, 1e-6);
  EXPECT_NEAR(j["target_pose"]["position"][1].get<double>(), 0.35, 1e-6);
  EXPECT_NEAR(j["target_pose"]["position"][2].get<double>(), -0.10, 1e-6);
  EXPECT_NEAR(j["image_grasp"]["width_px"].get<double>(), 25.0, 1e-12);
  EXPECT_TRUE(j.contains("gripper_opening_m"));
  const RobotModel model = RobotModel::load(robot());
  for (const char* t : {"pregrasp", "grasp"}) {
    const auto& tj = j["targets"][t];
    ASSERT_TRUE(tj["reachable"].get<bool>()) << t;
    JointVector q(7);
    int i = 0;
    for (const auto& name : model.joint_names()) q[i++] = tj["joints"][name].get<double>();
    EXPECT_TRUE(model.within_limits(q));
    EXPECT_GE(tj["min_limit_margin_rad"].get<double>(), 0.0);
  }
}

TEST_F(GraspCli, PlanUnreachableAndInvalidDepthExitNonZero) {
  const std::string camera = testing::config_path("configs/cameras/realsense_d435_640x480_metres.yaml");
  std::string depth = write_scene(dir_, 3.0);  // z = −2.05: out of reach
  CliRun r = run("plan --robot " + robot() + " --camera " + camera + " --grasp 320,240,22.918311805232928,25 --depth " + depth);
  EXPECT_EQ(r.code, 3);
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["status"], "grasp_unreachable");
  EXPECT_TRUE(j["targets"]["grasp"]["joints"].is_null());
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find("unreachable"), std::string::npos);

  depth = write_scene(dir_, 0.0);  // no valid depth at all
  r = run("plan --robot " + robot() + " --camera " + camera + " --grasp 320,240,22.918311805232928,25 --depth " + depth);
  EXPECT_EQ(r.code, 3);
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["status"], "invalid_depth");
  EXPECT_NE(r.err.find("invalid depth"), std::string::npos);
}

TEST_F(GraspCli, BadConfigNamesTheFile) {
  const fs::path bad = dir_ / "broken_robot.yaml";
  std::ofstream(bad) << "name: x\njoints: 3\n";
  const CliRun r = run("fk --robot " + bad.string() + " --q 0");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("broken_robot.yaml"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("joints"), std::string::npos) << r.err;
}

TEST_F(GraspCli, IkBenchSmallRunWritesJson) {
  const fs::path json = dir_ / "bench.json";
  const CliRun r = run("ik-bench --robot " + robot() + " --n 200 --seed 3 --json " + json.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(json));
  const int n = 200;
  EXPECT_EQ(j["n"].get<int>(), n);
  EXPECT_EQ(j["seed"].get<int>(), 3);
  EXPECT_EQ(j["time_budget_ms"].get<double>(), 5.0);  // the default
  EXPECT_EQ(j["budget_clock"], "thread_cpu");
  std::vector<std::string> names;
  for (const auto& s : j["solvers"]) {
    const std::string name = s["name"];
    names.push_back(name);
    const int successes = s["successes"].get<int>();
    EXPECT_DOUBLE_EQ(s["success_rate"].get<double>(), successes / double(n)) << name;
    EXPECT_GE(s["pose_reached_rate"].get<double>(), s["success_rate"].get<double>()) << name;  // success reaches the pose
    EXPECT_GT(s["mean_ms"].get<double>(), 0.0) << name;
    EXPECT_LE(s["median_ms"].get<double>(), s["p99_ms"].get<double>()) << name;
    EXPECT_LE(s["p99_ms"].get<double>(), s["max_ms"].get<double>()) << name;
    EXPECT_LE(s["mean_ms"].get<double>(), s["max_ms"].get<double>()) << name;
    // The Markdown row on stdout shows the same count.
    char row[128];
    std::snprintf(row, sizeof row, "| %s | %.2f %% (%d/%d) |", name.c_str(), 100.0 * successes / n, successes, n);
    EXPECT_NE(r.out.find(row), std::string::npos) << row << " not in\n" << r.out;
  }
  EXPECT_EQ(names, (std::vector<std::string>{"grasp_lm", "kdl_nr_jl", "kdl_lma", "kdl_lma_rr"}));
  // Every target is the FK of joints within limits, so reachable: our solver must find nearly all
  // (BaxterIk.EverySolutionReachesItsTargetWithinLimits allows 2 misses in 400).
  EXPECT_GE(j["solvers"][0]["successes"].get<int>(), n - 2);
}

}  // namespace
}  // namespace grasp::robot
