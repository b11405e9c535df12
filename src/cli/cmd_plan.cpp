// `grasp plan`: image grasp + depth image → base-frame grasp / pre-grasp poses and joint targets (JSON).
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>

#include "cli/command.h"
#include "cli/frame_options.h"
#include "common/check.h"
#include "robot/camera.h"
#include "robot/grasp_plan.h"
#include "robot/robot_model.h"
#include "robot/text_parse.h"

namespace {

struct PlanCommandArgs {
  std::string robot, camera, grasp, depth, json;
  grasp::cli::PlanArgs plan;
};

int run_plan(const PlanCommandArgs& a) {
  using namespace grasp::robot;
  const RobotModel model = RobotModel::load(a.robot);
  const Camera camera = Camera::load(a.camera);
  const std::vector<double> g = parse_number_list(a.grasp, 4, "--grasp");
  const ImageGrasp grasp{g[0], g[1], g[2] * M_PI / 180.0, g[3]};  // degrees, as predict prints them
  const cv::Mat depth = read_depth_image(a.depth);
  const PlanOptions opt = a.plan.plan_options(model);
  const PlanResult r = plan_grasp(model, camera, depth, grasp, opt);
  const std::string text = to_json(r).dump(2);
  if (a.json.empty()) {
    std::printf("%s\n", text.c_str());
  } else {
    std::ofstream out(a.json);
    GRASP_RUNTIME_CHECK(out.good(), "--json: expected a writable file, got '", a.json, "'");
    out << text << "\n";
    GRASP_RUNTIME_CHECK(out.good(), "--json: failed writing '", a.json, "'");
    std::printf("plan: %s -> %s\n", to_string(r.status), a.json.c_str());
  }
  if (!r.ok()) {
    std::fprintf(stderr, "grasp plan: %s\n", r.reason.c_str());
    return grasp::kExitRuntime;  // the target cannot be reached (README "Exit codes")
  }
  return 0;
}

const bool registered = grasp::cli::register_command(
    {"plan", "Image grasp + depth image -> grasp / pre-grasp joint targets for the arm (JSON)", [](CLI::App& sub) {
       auto a = std::make_shared<PlanCommandArgs>();
       sub.add_option("--robot", a->robot, "Robot YAML (e.g. configs/robots/baxter_left.yaml)")->required();
       sub.add_option("--camera", a->camera, "Camera YAML (e.g. configs/cameras/realsense_d435_640x480.yaml)")->required();
       sub.add_option("--grasp", a->grasp, "x,y,angle_deg,width_px: centre column,row; angle in degrees CCW on screen (predict's angle deg); opening (px)")
           ->required();
       sub.add_option("--depth", a->depth, "Depth image (TIFF/PNG, read unchanged, times the camera's depth_scale)")->required();
       sub.add_option("--json", a->json, "Write the JSON here (default: stdout)");
       a->plan.add_to(sub);
       return [a] { return run_plan(*a); };
     }});

}  // namespace
