// `grasp predict`: the best grasps on one RGB-D (or, for RGB-only models, RGB) image in full-image pixels,
// optionally planned for the arm.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>

#include "cli/command.h"
#include "cli/frame_options.h"
#include "cli/precision_option.h"
#include "common/check.h"
#include "common/suggest.h"
#include "common/safetensors.h"
#include "data/depth_validity.h"
#include "data/image_io.h"
#include "eval/eval_run.h"
#include "app/predict_plan.h"
#include "eval/visualize.h"
#include "nn/checkpoint.h"
#include "robot/camera.h"
#include "robot/grasp_plan.h"
#include "robot/robot_model.h"

namespace {

namespace fs = std::filesystem;
using namespace grasp;

struct PredictArgs {
  cli::ModelArgs model;
  cli::DetectArgs detect;
  cli::PlanArgs plan;
  std::string rgb, depth, vis, json, camera, robot, save_input;
  std::string precision = "fp32";
  int candidates = 5;  // with --robot: detections planned, strongest first, until one is executable
};

nlohmann::ordered_json grasp_json(const Grasp& g) {
  nlohmann::ordered_json corners = nlohmann::ordered_json::array();
  for (const PointRC& p : g.to_rect().pts) corners.push_back({p.r, p.c});
  return {{"center_xy", {g.center.c, g.center.r}},
          {"center_rc", {g.center.r, g.center.c}},
          {"angle_deg", g.angle * 180.0 / M_PI},
          {"angle_rad", g.angle},
          {"opening_px", g.length},
          {"jaw_px", g.width},
          {"quality", g.quality},
          {"corners_rc", corners}};
}

// The plan on standard output: which grasp the arm executes, the stronger ones it cannot and why,
// and the joint targets (radians, in the robot's joint order).
void print_plan(const app::FrameResult& fr) {
  const robot::PlanResult& plan = fr.plan;
  if (fr.planned_rank > 0) {
    std::printf("plan: ok: grasp %d (quality %.3f), opening %.1f cm at %.3f m (gripper %.1f-%.1f cm)\n", fr.planned_rank,
                fr.planned_grasp.quality, plan.object_width_m * 100.0, plan.depth_m, plan.gripper_min_m * 100.0,
                plan.gripper_max_m * 100.0);
  } else {
    std::printf("plan: %s: none of the %zu strongest grasps can be executed\n", robot::to_string(plan.status),
                fr.refused.size());
  }
  for (const auto& f : fr.refused)
    std::printf("  refused grasp %d (quality %.3f): %s: %s\n", f.rank, f.grasp.quality, robot::to_string(f.status),
                f.reason.c_str());
  if (fr.planned_rank == 0) return;
  std::string names;
  for (const auto& n : plan.joint_names) names += (names.empty() ? "" : " ") + n;
  std::printf("joint targets (rad; %s):\n", names.c_str());
  for (const auto* t : {&plan.pregrasp, &plan.grasp}) {
    std::string q;
    for (Eigen::Index i = 0; i < t->ik.q.size(); ++i) q += str_cat(i ? " " : "", std::round(t->ik.q[i] * 1e4) / 1e4);
    std::printf("  %-8s %s\n", t == &plan.pregrasp ? "pregrasp" : "grasp", q.c_str());
  }
}

int run_predict(const PredictArgs& a) {
  for (const auto& [flag, file] : {std::pair{"--checkpoint", a.model.checkpoint}, {"--rgb", a.rgb}, {"--depth", a.depth}})
    GRASP_CHECK(file.empty() || fs::is_regular_file(file), flag, ": expected an existing file, got '", file, "'", did_you_mean_path(file));
  const app::FrameOptions frame_options = a.detect.frame_options();
  GRASP_CHECK(a.save_input.empty() || frame_options.framing.mode != eval::FramingMode::kTiles,
              "--save-input: with --crop tiles the network reads several windows, not one input; use --crop whole, "
              "center or x,y");
  GRASP_CHECK(a.camera.empty() == a.robot.empty(), "--camera and --robot: expected both or neither, got only ",
              a.camera.empty() ? "--robot" : "--camera");

  const auto model = a.model.load();
  // An RGB-only model (RGI-NNet, GI-NNet RGB) predicts from colour alone; the 3-D plan needs depth.
  GRASP_CHECK(!a.depth.empty() || model->config.input_channels == 3, "--depth: model '", model->config.arch, "' of ",
              a.model.checkpoint, " takes ", model->config.input_channels, " input channels (",
              model->config.input_channels == 1 ? "depth" : "RGB-D", "), so it needs a depth image; got none");
  GRASP_CHECK(!a.depth.empty() || a.robot.empty(), "--camera/--robot: planning the 3-D grasp needs --depth, got none");
  // Robot files are read before the network runs, so a bad YAML fails at once.
  std::optional<robot::RobotModel> robot_model;
  std::optional<robot::Camera> camera;
  if (!a.robot.empty()) {
    robot_model = robot::RobotModel::load(a.robot);
    camera = robot::Camera::load(a.camera);
  }

  std::vector<std::string> warnings;  // what decoding changed, on stderr and in the JSON
  std::string note;
  app::Frame frame;
  frame.rgb_name = a.rgb;
  frame.depth_name = a.depth;
  frame.rgb = data::read_rgb_image(a.rgb, &note);
  if (!note.empty()) warnings.push_back(note);
  const cv::Mat& rgb = frame.rgb;
  if (!a.depth.empty()) {
    frame.depth_m = data::read_depth_image(a.depth);
    GRASP_CHECK(rgb.size() == frame.depth_m.size(), "--rgb ", a.rgb, " and --depth ", a.depth,
                ": expected the same size, got ", rgb.cols, " x ", rgb.rows, " and ", frame.depth_m.cols, " x ",
                frame.depth_m.rows);
    if (robot_model) frame.plan_depth = robot::read_depth_image(a.depth);  // unchanged, times depth_scale
  }
  GRASP_CHECK(a.candidates >= 1, "--candidates: expected at least 1, got ", a.candidates);
  std::optional<app::FramePlanner> planner;
  if (robot_model)
    planner.emplace(app::FramePlanner{*robot_model, *camera, a.plan.plan_options(*robot_model), a.candidates});
  const app::FrameResult fr = app::predict_and_plan(*model, frame, frame_options, planner ? &*planner : nullptr);
  warnings.insert(warnings.end(), fr.warnings.begin(), fr.warnings.end());
  for (const auto& w : warnings) std::fprintf(stderr, "predict: warning: %s\n", w.c_str());
  const eval::PredictResult& p = fr.predict;

  if (!a.save_input.empty()) {
    const auto& x = p.crop.input;  // [C, H, W], what the network read
    write_file_atomic(a.save_input, x.data(), x.size() * sizeof(float));
    std::printf("predict: wrote the network input [1, %d, %d, %d] (float32, little-endian, row-major) to %s\n",
                p.crop.channels, p.crop.rows, p.crop.cols, a.save_input.c_str());
  }
  std::printf("%s: %d x %d, %s; %s forward %.1f ms\n", a.rgb.c_str(), rgb.cols, rgb.rows, fr.framing.c_str(),
              model->config.arch.c_str(), p.forward_ms);
  if (p.grasps.empty()) {
    std::printf("no grasp: no quality peak above %.3g\n", a.detect.threshold);
  } else {
    // With a camera, the opening in metres at each grasp's measured depth beside its pixels.
    const bool metric = planner.has_value();
    std::printf("| rank | x (col) | y (row) | angle deg | opening px |%s jaw px | quality |\n", metric ? " opening cm |" : "");
    std::printf("|---:|---:|---:|---:|---:|%s---:|---:|\n", metric ? "---:|" : "");
    for (size_t i = 0; i < p.grasps.size(); ++i) {
      const Grasp& g = p.grasps[i];
      std::string cm;
      if (metric) {
        const double w = robot::measured_opening_m(*camera, frame.plan_depth, app::image_grasp_of(g), planner->options);
        cm = std::isfinite(w) ? str_cat(" ", std::round(w * 1000.0) / 10.0, " |") : " n/a |";
      }
      std::printf("| %zu | %.0f | %.0f | %.1f | %.1f |%s %.1f | %.3f |\n", i + 1, g.center.c, g.center.r,
                  g.angle * 180.0 / M_PI, g.length, cm.c_str(), g.width, g.quality);
    }
  }
  if (!p.grasps.empty() && static_cast<int>(p.grasps.size()) < a.detect.top_k)
    std::printf("%zu of --top-k %d: no other quality peak above %.3g at least %d px from a stronger one\n",
                p.grasps.size(), a.detect.top_k, a.detect.threshold, a.detect.min_distance);

  nlohmann::ordered_json j;
  j["checkpoint"] = a.model.checkpoint;
  j["arch"] = model->config.arch;
  j["input_channels"] = model->config.input_channels;
  j["rgb"] = a.rgb;
  j["depth"] = a.depth.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(a.depth);
  j["image_size"] = {{"rows", rgb.rows}, {"cols", rgb.cols}};
  j["framing"] = fr.framing;
  j["crop"] = {{"top", p.crop.top}, {"left", p.crop.left}, {"rows", p.crop.rows}, {"cols", p.crop.cols}};
  j["forward_ms"] = p.forward_ms;
  if (!warnings.empty()) j["warnings"] = warnings;
  j["grasps"] = nlohmann::ordered_json::array();
  for (const Grasp& g : p.grasps) j["grasps"].push_back(grasp_json(g));

  if (robot_model) {
    if (!fr.planned) {
      j["plan"] = nullptr;
    } else {
      j["plan"] = robot::to_json(fr.plan);
      j["plan_rank"] = fr.planned_rank > 0 ? nlohmann::ordered_json(fr.planned_rank) : nlohmann::ordered_json(nullptr);
      j["refused"] = nlohmann::ordered_json::array();
      for (const auto& f : fr.refused)
        j["refused"].push_back({{"rank", f.rank}, {"status", robot::to_string(f.status)}, {"reason", f.reason},
                                {"object_width_m", f.object_width_m}, {"grasp", grasp_json(f.grasp)}});
      print_plan(fr);
    }
  }
  const std::string& plan_failure = fr.plan_failure;

  if (!a.json.empty()) {
    const std::string text = j.dump(2) + "\n";
    write_file_atomic(a.json, text.data(), text.size());
  }
  if (!a.vis.empty()) {
    // The panel of the window the grasps came from: grasps moved into its pixels.
    std::vector<Grasp> in_crop = p.grasps;
    const double scale = frame_options.framing.scale;  // the crop is in resized pixels
    for (Grasp& g : in_crop) {
      g.center = {g.center.r * scale - p.crop.top, g.center.c * scale - p.crop.left};
      g.length *= scale;
      g.width *= scale;
    }
    eval::PanelOptions panel;
    panel.scale = p.crop.rows <= 256 ? 2 : 1;  // a crop drawn large, a whole frame as it is
    panel.title = fs::path(a.rgb).filename().string() + "  " + fr.framing;
    eval::write_panel_png(a.vis, p.crop.rgb, {}, in_crop, p.maps, panel);
  }
  if (!plan_failure.empty()) {
    std::fprintf(stderr, "grasp predict: plan failed: %s\n", plan_failure.c_str());
    return kExitRuntime;  // the target cannot be reached (README "Exit codes")
  }
  return 0;
}

const bool registered = grasp::cli::register_command(
    {"predict", "Best grasps on one RGB-D image (full-image pixels); with --camera/--robot also the arm's joint targets",
     [](CLI::App& sub) {
       auto a = std::make_shared<PredictArgs>();
       a->model.add_to(sub);
       sub.add_option("--rgb", a->rgb, "RGB image (PNG)")->required();
       sub.add_option("--depth", a->depth,
                      "Depth image (float32 TIFF in metres, or 16-bit PNG in mm); not needed by RGB-only models "
                      "unless --robot plans the grasp");
       a->detect.add_to(sub);
       sub.add_option("--vis", a->vis, "Write a PNG of the crop with the grasps and the maps");
       sub.add_option("--json", a->json, "Write the grasps (and the plan) as JSON");
       sub.add_option("--save-input", a->save_input,
                      "Write the network input [1, C, 224, 224] as raw float32 (e.g. for an exported ONNX model)");
       sub.add_option("--camera", a->camera, "Camera YAML: plan the best grasp (needs --robot)");
       sub.add_option("--robot", a->robot, "Robot YAML: plan the best grasp (needs --camera)");
       a->plan.add_to(sub);  // the plan's options, as `grasp plan`
       sub.add_option("--candidates", a->candidates,
                      "With --robot: plan the N strongest grasps in turn and keep the first the arm can execute "
                      "(opening within the gripper at its depth, both joint targets reachable)")
           ->capture_default_str();
       grasp::cli::add_precision_option(sub, a->precision);
       return [a] {
         grasp::cli::apply_precision(a->precision);
         return run_predict(*a);
       };
     }});

}  // namespace
