// `grasp predict` end to end on a real Cornell image: grasps in full-image pixels (JSON, table,
// figure), agreement with eval when cropped at the GT centre, the arm plan, and one-line errors.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "robot/camera.h"
#include "robot/robot_model.h"
#include "support/cli_run.h"
#include "support/shared.h"

namespace {

namespace fs = std::filesystem;
using grasp::testing::CliRun;
using grasp::testing::run_grasp;
using grasp::testing::Scratch;
using grasp::testing::count_lines;
using grasp::testing::expect_one_line_error;
using grasp::testing::slurp;



// Corners (row, col) of the parsable rectangles of a cpos file ("x y" per line, NaN lines skipped).
struct Box {
  double r0 = 1e9, c0 = 1e9, r1 = -1e9, c1 = -1e9;
  double sum_r = 0, sum_c = 0;
  int n = 0;
};
Box gt_box(const fs::path& cpos) {
  std::ifstream in(cpos);
  std::vector<std::pair<double, double>> pts;
  Box b;
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);)
    if (line.find_first_not_of(" \t\r") != std::string::npos) lines.push_back(line);
  for (size_t i = 0; i + 3 < lines.size(); i += 4) {
    std::vector<std::pair<double, double>> rect;
    for (size_t k = 0; k < 4; ++k) {
      std::istringstream ls(lines[i + k]);
      double x = NAN, y = NAN;
      ls >> x >> y;
      rect.emplace_back(std::nearbyint(y), std::nearbyint(x));
    }
    if (std::all_of(rect.begin(), rect.end(), [](auto& p) { return std::isfinite(p.first) && std::isfinite(p.second); }))
      for (auto [r, c] : rect) {
        b.r0 = std::min(b.r0, r), b.r1 = std::max(b.r1, r), b.c0 = std::min(b.c0, c), b.c1 = std::max(b.c1, c);
        b.sum_r += r, b.sum_c += c, ++b.n;
      }
  }
  return b;
}

nlohmann::json reference_grasp(const fs::path& golden, const std::string& id) {
  const auto ref = nlohmann::json::parse(slurp(golden));
  for (const auto& r : ref["per_image"])
    if (r["id"] == id) return r["grasp"];
  ADD_FAILURE() << "no reference entry for " << id;
  return {};
}


}  // namespace

// Centre crop of pcd0100: the grasps lie inside the image and on the object (the GT rectangles'
// bounding box), strongest first; the table, the JSON and the figure agree.
TEST(PredictCli, Pcd0100CentreCropGivesFullImageGraspsOnTheObject) {
  GRASP_SHARED_FILE(rgb, "data/cornell/01/pcd0100r.png");
  GRASP_SHARED_FILE(depth, "data/cornell/01/pcd0100d.tiff");
  GRASP_SHARED_FILE(cpos, "data/cornell/01/pcd0100cpos.txt");
  GRASP_SHARED_FILE(ginnet, "weights/ginnet_authors_epoch06.safetensors");
  Scratch s("centre");
  const fs::path json = s.dir / "p.json", vis = s.dir / "p.png";
  const CliRun r = run_grasp(s, "predict --checkpoint " + ginnet.string() + " --rgb " + rgb.string() + " --depth " +
                                    depth.string() + " --crop center --top-k 3 --json " + json.string() + " --vis " + vis.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(json));
  EXPECT_EQ(j["arch"], "ginnet");
  EXPECT_EQ(j["framing"], "crop 224 px at top 128, left 208");
  EXPECT_EQ(j["image_size"]["rows"], 480);
  EXPECT_EQ(j["image_size"]["cols"], 640);
  EXPECT_EQ(j["crop"]["top"], 240 - 112);
  EXPECT_EQ(j["crop"]["left"], 320 - 112);
  ASSERT_GE(j["grasps"].size(), 1u);
  ASSERT_LE(j["grasps"].size(), 3u);
  const Box box = gt_box(cpos);
  ASSERT_GT(box.n, 0);
  const auto& best = j["grasps"][0];
  const double x = best["center_xy"][0], y = best["center_xy"][1];
  EXPECT_EQ(best["center_rc"][0].get<double>(), y);
  EXPECT_EQ(best["center_rc"][1].get<double>(), x);
  EXPECT_TRUE(x >= 0 && x < 640 && y >= 0 && y < 480) << x << "," << y;
  EXPECT_TRUE(y >= box.r0 && y <= box.r1 && x >= box.c0 && x <= box.c1)
      << "grasp (" << x << ", " << y << ") outside the GT box rows " << box.r0 << ".." << box.r1 << " cols " << box.c0
      << ".." << box.c1;
  EXPECT_GT(best["opening_px"].get<double>(), 0);
  EXPECT_NEAR(best["jaw_px"].get<double>(), best["opening_px"].get<double>() / 2, 1e-9);
  EXPECT_GT(best["quality"].get<double>(), 0.2);
  EXPECT_EQ(best["corners_rc"].size(), 4u);
  for (size_t k = 1; k < j["grasps"].size(); ++k)
    EXPECT_LE(j["grasps"][k]["quality"].get<double>(), j["grasps"][k - 1]["quality"].get<double>());
  char row[64];
  std::snprintf(row, sizeof row, "| 1 | %.0f | %.0f |", x, y);
  EXPECT_NE(r.out.find(row), std::string::npos) << r.out;
  const cv::Mat png = cv::imread(vis.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(png.empty());
  EXPECT_GE(png.cols, 4 * 224);
}

// Cropped at the GT centre (as the dataset does), predict finds eval's top-1 grasp plus the crop origin.
TEST(PredictCli, CropAtTheGtCentreReproducesTheReferenceGrasp) {
  GRASP_SHARED_FILE(rgb, "data/cornell/01/pcd0101r.png");
  GRASP_SHARED_FILE(depth, "data/cornell/01/pcd0101d.tiff");
  GRASP_SHARED_FILE(cpos, "data/cornell/01/pcd0101cpos.txt");
  GRASP_SHARED_FILE(weights, "weights/grconvnet3_ch16_epoch30.safetensors");
  GRASP_SHARED_FILE(golden, "golden/reference_eval_grconvnet3_ch16_epoch30.json");
  const Box box = gt_box(cpos);
  const long cr = long(std::trunc(box.sum_r / box.n)), cc = long(std::trunc(box.sum_c / box.n));
  const long top = std::max(0L, std::min(cr - 112, 480L - 224)), left = std::max(0L, std::min(cc - 112, 640L - 224));
  Scratch s("gtcentre");
  const fs::path json = s.dir / "p.json";
  const CliRun r = run_grasp(s, "predict --checkpoint " + weights.string() + " --arch grconvnet --rgb " + rgb.string() +
                                    " --depth " + depth.string() + " --crop " + std::to_string(cc) + "," +
                                    std::to_string(cr) + " --json " + json.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(json));
  EXPECT_EQ(j["crop"]["top"], top);
  EXPECT_EQ(j["crop"]["left"], left);
  ASSERT_EQ(j["grasps"].size(), 1u);
  const auto want = reference_grasp(golden, "pcd0101");
  EXPECT_EQ(j["grasps"][0]["center_rc"][0].get<double>(), want["center_rc"][0].get<double>() + top);
  EXPECT_EQ(j["grasps"][0]["center_rc"][1].get<double>(), want["center_rc"][1].get<double>() + left);
  EXPECT_NEAR(j["grasps"][0]["angle_rad"].get<double>(), want["angle"].get<double>(), 1e-4);
  EXPECT_NEAR(j["grasps"][0]["opening_px"].get<double>(), want["length"].get<double>(), 1e-2);
}

// With --camera/--robot the best grasp is planned: "plan" in the JSON. On pcd0100 (centre crop) the best grasp
// opens about 76 px at about 1.03 m: 76 x 1.03 / fx = 0.126 m (pinhole), wider than the Baxter
// gripper's 0.058 m maximum, so the plan fails with opening_out_of_range (exit 2, one stderr line)
// while both arm poses, straight down at the back-projected point, are reachable.
TEST(PredictCli, CameraAndRobotPlanTheBestGraspAndRejectItsOpening) {
  GRASP_SHARED_FILE(rgb, "data/cornell/01/pcd0100r.png");
  GRASP_SHARED_FILE(depth, "data/cornell/01/pcd0100d.tiff");
  GRASP_SHARED_FILE(ginnet, "weights/ginnet_authors_epoch06.safetensors");
  const fs::path camera = fs::path(GRASP_SOURCE_DIR) / "configs/cameras/realsense_d435_640x480_metres.yaml";
  const fs::path robot = fs::path(GRASP_SOURCE_DIR) / "configs/robots/baxter_left.yaml";
  if (!fs::exists(camera) || !fs::exists(robot)) GTEST_SKIP() << "no camera/robot configs in " << GRASP_SOURCE_DIR;
  Scratch s("plan");
  const fs::path json = s.dir / "p.json";
  const CliRun r = run_grasp(s, "predict --checkpoint " + ginnet.string() + " --rgb " + rgb.string() + " --depth " +
                                    depth.string() + " --crop center --camera " + camera.string() + " --robot " + robot.string() +
                                    " --json " + json.string());
  EXPECT_EQ(r.code, 3) << r.err;  // a runtime failure: the grasp cannot be executed
  EXPECT_EQ(count_lines(r.err), 1u) << r.err;
  EXPECT_NE(r.err.find("plan failed: none of the 1 strongest grasps can be executed (1 opening_out_of_range)"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.out.find("plan: opening_out_of_range"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(slurp(json));
  ASSERT_TRUE(j.contains("plan")) << j.dump();
  const auto& plan = j["plan"];
  ASSERT_TRUE(plan.is_object()) << j.dump();
  EXPECT_FALSE(plan["success"].get<bool>());
  EXPECT_EQ(plan["status"], "opening_out_of_range");

  // The plan is made for the best grasp, at the depth image's value there.
  const auto& g = j["grasps"][0];
  const double x = g["center_xy"][0], y = g["center_xy"][1], width_px = g["opening_px"];
  EXPECT_NEAR(plan["image_grasp"]["x"].get<double>(), x, 1e-9);
  EXPECT_NEAR(plan["image_grasp"]["y"].get<double>(), y, 1e-9);
  EXPECT_NEAR(plan["image_grasp"]["width_px"].get<double>(), width_px, 1e-4);
  const double d = plan["depth_m"];
  const cv::Mat depth_image = cv::imread(depth.string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(depth_image.type(), CV_32FC1);
  EXPECT_NEAR(d, depth_image.at<float>(int(y), int(x)), 0.02);  // a median over a small window

  // Pinhole back-projection into the base frame, and the opening in metres.
  const grasp::robot::Camera cam = grasp::robot::Camera::load(camera.string());
  const grasp::robot::RobotModel model = grasp::robot::RobotModel::load(robot.string());
  const Eigen::Vector3d base = cam.T_base_camera * Eigen::Vector3d((x - cam.cx) / cam.fx * d, (y - cam.cy) / cam.fy * d, d);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(plan["target_pose"]["position"][i].get<double>(), base[i], 1e-9) << i;
  const double width_m = width_px * d / cam.fx;
  EXPECT_NEAR(plan["object_width_m"].get<double>(), width_m, 1e-6);
  EXPECT_GT(width_m, model.gripper().max_opening_m);  // why the plan fails
  EXPECT_DOUBLE_EQ(plan["gripper_opening_m"].get<double>(), model.gripper().max_opening_m);  // clipped
  // The arm itself reaches both poses, within its joint limits.
  for (const char* t : {"pregrasp", "grasp"}) {
    const auto& target = plan["targets"][t];
    ASSERT_TRUE(target["reachable"].get<bool>()) << t;
    grasp::robot::JointVector q(model.dof());
    for (int i = 0; i < model.dof(); ++i) q[i] = target["joints"][model.joint_names()[i]].get<double>();
    EXPECT_TRUE(model.within_limits(q)) << t;
    EXPECT_LE(target["position_error_m"].get<double>(), 1e-5) << t;
  }
}

TEST(PredictCli, BadInputsGiveOneLineAndExitTwo) {
  GRASP_SHARED_FILE(rgb, "data/cornell/01/pcd0100r.png");
  GRASP_SHARED_FILE(depth, "data/cornell/01/pcd0100d.tiff");
  GRASP_SHARED_FILE(jacquard, "data/jacquard");
  GRASP_SHARED_FILE(ginnet, "weights/ginnet_authors_epoch06.safetensors");
  Scratch s("bad");
  const std::string w = " --checkpoint " + ginnet.string();
  const std::string images = " --rgb " + rgb.string() + " --depth " + depth.string();
  expect_one_line_error(run_grasp(s, "predict" + w + " --rgb " + (s.dir / "none.png").string() + " --depth " +
                                         depth.string()),
                        "none.png");
  expect_one_line_error(run_grasp(s, "predict" + w + " --arch grconvnet" + images), "holds a 'ginnet' model");
  expect_one_line_error(run_grasp(s, "predict" + w + images + " --crop left"), "--crop");
  expect_one_line_error(run_grasp(s, "predict" + w + images + " --crop 700,10"), "--crop");
  expect_one_line_error(run_grasp(s, "predict" + w + images + " --camera x.yaml"), "--robot");
  // The authors' GI-NNet takes RGB-D: without --depth it is refused, naming the option and the model.
  expect_one_line_error(run_grasp(s, "predict" + w + " --rgb " + rgb.string()), "--depth: model 'ginnet'");
  fs::path other_depth;
  for (const auto& e : fs::recursive_directory_iterator(jacquard))
    if (e.path().string().find("_perfect_depth.tiff") != std::string::npos) other_depth = e.path();
  ASSERT_FALSE(other_depth.empty());
  expect_one_line_error(run_grasp(s, "predict" + w + " --rgb " + rgb.string() + " --depth " + other_depth.string()),
                        "same size");
}

// Missing depth at predict time: none valid is refused naming the file; some missing is filled,
// said on stderr and in the JSON, and the grasp stays the one of the intact image when the hole is
// away from it.
TEST(PredictCli, MissingDepthIsRefusedOrFilledAndSaid) {
  GRASP_SHARED_FILE(rgb, "data/cornell/01/pcd0100r.png");
  GRASP_SHARED_FILE(depth, "data/cornell/01/pcd0100d.tiff");
  GRASP_SHARED_FILE(ginnet, "weights/ginnet_authors_epoch06.safetensors");
  Scratch s("predict_missing_depth");
  const cv::Mat d = cv::imread(depth.string(), cv::IMREAD_UNCHANGED);
  const fs::path empty = s.dir / "empty.tiff", holed = s.dir / "holed.tiff";
  ASSERT_TRUE(cv::imwrite(empty.string(), cv::Mat(d.size(), CV_32F, cv::Scalar(std::nanf("")))));
  cv::Mat h = d.clone();
  h(cv::Rect(0, 0, 64, 480)).setTo(-1.0f);  // the left 64 columns: outside the centre crop
  ASSERT_TRUE(cv::imwrite(holed.string(), h));
  const std::string base = "predict --checkpoint " + ginnet.string() + " --rgb " + rgb.string();
  expect_one_line_error(run_grasp(s, base + " --depth " + empty.string()), "empty.tiff: 0.0 % of the pixels are valid");

  const fs::path a = s.dir / "a.json", b = s.dir / "b.json";
  const CliRun intact = run_grasp(s, base + " --depth " + depth.string() + " --json " + a.string());
  const CliRun filled = run_grasp(s, base + " --depth " + holed.string() + " --json " + b.string());
  ASSERT_EQ(intact.code, 0) << intact.err;
  ASSERT_EQ(filled.code, 0) << filled.err;
  EXPECT_NE(filled.err.find("predict: warning: depth: " + holed.string() + ": 10.0 % missing"), std::string::npos)
      << filled.err;
  const auto ja = nlohmann::json::parse(slurp(a)), jb = nlohmann::json::parse(slurp(b));
  EXPECT_FALSE(ja.contains("warnings"));
  ASSERT_TRUE(jb.contains("warnings"));
  EXPECT_NE(jb["warnings"][0].get<std::string>().find("30720 negative"), std::string::npos) << jb["warnings"];
  EXPECT_EQ(ja["grasps"][0]["center_rc"], jb["grasps"][0]["center_rc"]);
}

// pcd0126 with the committed model, centre crop: the strongest grasp opens wider than Baxter's gripper, the second
// fits and is reachable, so the answer is the second (its joint targets printed), the first listed
// as refused; with --candidates 1 nothing can be executed (exit 3).
TEST(PredictCli, WithARobotTheAnswerIsTheBestGraspTheArmCanExecute) {
  GRASP_SHARED_FILE(rgb, "data/cornell/01/pcd0126r.png");
  GRASP_SHARED_FILE(depth, "data/cornell/01/pcd0126d.tiff");
  const fs::path src = GRASP_SOURCE_DIR;
  Scratch s("plan_executable");
  const fs::path json = s.dir / "p.json";
  const std::string cmd = "predict --checkpoint " + (src / "models/ginnet_cornell75.safetensors").string() + " --rgb " +
                          rgb.string() + " --depth " + depth.string() + " --robot " +
                          (src / "configs/robots/baxter_left.yaml").string() + " --camera " +
                          (src / "configs/cameras/realsense_d435_640x480_metres.yaml").string() + " --crop center --top-k 3";
  const CliRun r = run_grasp(s, cmd + " --json " + json.string());
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  EXPECT_NE(r.out.find("plan: ok: grasp 2 ("), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("refused grasp 1 ("), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("joint targets (rad; left_s0 left_s1 left_e0 left_e1 left_w0 left_w1 left_w2):"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("opening cm"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(slurp(json));
  EXPECT_EQ(j["plan_rank"], 2);
  ASSERT_EQ(j["refused"].size(), 1u) << j.dump();
  EXPECT_EQ(j["refused"][0]["status"], "opening_out_of_range");
  EXPECT_GT(j["refused"][0]["object_width_m"].get<double>(), j["plan"]["gripper_range_m"][1].get<double>());
  EXPECT_EQ(j["plan"]["status"], "ok");
  // The executed grasp is the second strongest: a lower quality than the refused one.
  const double executed_q = j["grasps"][1]["quality"], refused_q = j["refused"][0]["grasp"]["quality"];
  EXPECT_LT(executed_q, refused_q);
  EXPECT_NEAR(j["plan"]["image_grasp"]["x"].get<double>(), j["grasps"][1]["center_xy"][0].get<double>(), 1e-9);
  const CliRun one = run_grasp(s, cmd + " --candidates 1");
  EXPECT_EQ(one.code, 3) << one.err;
  EXPECT_NE(one.err.find("none of the 1 strongest grasps can be executed (1 opening_out_of_range)"), std::string::npos)
      << one.err;
}
