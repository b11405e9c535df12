// app::predict_and_plan: the answer is the best grasp the arm can execute (a weaker one when the
// strongest does not fit the gripper), refused ones are listed, the framing is reported, and input
// that cannot be used is refused naming the image.
#include <gtest/gtest.h>

#include "app/predict_plan.h"
#include "common/check.h"
#include "data/image_io.h"
#include "nn/checkpoint.h"
#include "robot/grasp_plan.h"
#include "support/error_of.h"
#include "support/shared.h"

using namespace grasp;
using grasp::testing::error_of;
namespace fs = std::filesystem;

namespace {

app::Frame cornell_frame(const fs::path& rgb, const fs::path& depth) {
  app::Frame f;
  f.rgb = data::read_rgb_image(rgb);
  f.depth_m = data::read_depth_image(depth);
  f.plan_depth = robot::read_depth_image(depth.string());
  f.rgb_name = rgb.string();
  f.depth_name = depth.string();
  return f;
}

}  // namespace

// pcd0126, centre crop: the strongest detection needs a wider opening than Baxter's gripper, the
// second fits and is reachable, so the second is executed and the first refused with its reason.
TEST(PredictPlan, TheAnswerIsTheStrongestGraspTheArmCanExecute) {
  GRASP_SHARED_FILE(rgb, "data/cornell/01/pcd0126r.png");
  GRASP_SHARED_FILE(depth, "data/cornell/01/pcd0126d.tiff");
  const fs::path src = GRASP_SOURCE_DIR;
  auto model = nn::load_model((src / "models/ginnet_cornell75.safetensors").string());
  const robot::RobotModel arm = robot::RobotModel::load((src / "configs/robots/baxter_left.yaml").string());
  const robot::Camera camera = robot::Camera::load((src / "configs/cameras/realsense_d435_640x480_metres.yaml").string());
  app::FrameOptions options;
  options.framing = eval::parse_framing("center", 224);
  const app::FramePlanner planner{arm, camera, {}, 5};
  const app::FrameResult r = app::predict_and_plan(*model, cornell_frame(rgb, depth), options, &planner);
  EXPECT_EQ(r.framing, "crop 224 px at top 128, left 208");
  ASSERT_TRUE(r.planned);
  EXPECT_EQ(r.planned_rank, 2);
  EXPECT_TRUE(r.plan.ok()) << r.plan.reason;
  EXPECT_TRUE(r.plan_failure.empty()) << r.plan_failure;
  ASSERT_EQ(r.refused.size(), 1u);
  EXPECT_EQ(r.refused[0].rank, 1);
  EXPECT_EQ(r.refused[0].status, robot::PlanStatus::kOpeningOutOfRange);
  EXPECT_GT(r.refused[0].object_width_m, 0.058);
  EXPECT_LT(r.planned_grasp.quality, r.refused[0].grasp.quality);
  ASSERT_EQ(r.predict.grasps.size(), 1u);  // top-k 1 shown; the planner looked further

  // One candidate only: nothing executable, and the failure says why.
  const app::FramePlanner one{arm, camera, {}, 1};
  const app::FrameResult f = app::predict_and_plan(*model, cornell_frame(rgb, depth), options, &one);
  EXPECT_EQ(f.planned_rank, 0);
  EXPECT_EQ(f.plan_failure.rfind("none of the 1 strongest grasps can be executed (1 opening_out_of_range)", 0), 0u)
      << f.plan_failure;
}

TEST(PredictPlan, UnusableFramesAreRefusedNamingTheImage) {
  GRASP_SHARED_FILE(rgb, "data/cornell/01/pcd0126r.png");
  GRASP_SHARED_FILE(depth, "data/cornell/01/pcd0126d.tiff");
  auto model = nn::load_model((fs::path(GRASP_SOURCE_DIR) / "models/ginnet_cornell75.safetensors").string());
  app::Frame frame = cornell_frame(rgb, depth);
  app::FrameOptions options;
  options.framing = eval::parse_framing("700,10", 224);
  EXPECT_EQ(error_of([&] { app::predict_and_plan(*model, frame, options); }),
            rgb.string() + ": --crop: expected a pixel inside the 640 x 480 image, got x=700, y=10");
  frame.depth_m = cv::Mat();
  options.framing = eval::Framing{};
  EXPECT_NE(error_of([&] { app::predict_and_plan(*model, frame, options); }).find("so it needs a depth image; got none"),
            std::string::npos);
}
