// `grasp predict`: the best grasps on one RGB-D (or, for RGB-only models, RGB) image in full-image pixels,
// optionally planned for the arm.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>

#include "cli/command.h"
#include "cli/precision_option.h"
#include "common/check.h"
#include "common/safetensors.h"
#include "data/depth_validity.h"
#include "data/image_io.h"
#include "eval/eval_run.h"
#include "eval/visualize.h"
#include "nn/checkpoint.h"
#include "robot/camera.h"
#include "robot/grasp_plan.h"
#include "robot/robot_model.h"

namespace {

namespace fs = std::filesystem;
using namespace grasp;

struct PredictArgs {
  std::string checkpoint, arch, rgb, depth, crop = "center", vis, json, camera, robot, save_input;
  std::string precision = "fp32";
  int channel_size = 0, input_channels = 0;
  int top_k = 1, min_distance = 20;
  double threshold = 0.2, min_valid_depth = data::kDefaultMinValidDepth;
  bool smooth_angle = false;
};

// --crop: "center" (the image centre) or "x,y" (column, row in full-image pixels).
PointRC parse_crop_center(const std::string& text, int rows, int cols) {
  if (text == "center" || text == "centre") return {double(rows / 2), double(cols / 2)};
  const size_t comma = text.find(',');
  GRASP_CHECK(comma != std::string::npos, "--crop: expected 'center' or 'x,y' (column,row), got '", text, "'");
  const std::string xs = text.substr(0, comma), ys = text.substr(comma + 1);
  char *x_end = nullptr, *y_end = nullptr;
  const double x = std::strtod(xs.c_str(), &x_end), y = std::strtod(ys.c_str(), &y_end);
  GRASP_CHECK(!xs.empty() && !ys.empty() && *x_end == 0 && *y_end == 0 && std::isfinite(x) && std::isfinite(y),
              "--crop: expected 'center' or 'x,y' with two numbers, got '", text, "'");
  GRASP_CHECK(x >= 0 && x < cols && y >= 0 && y < rows, "--crop: expected a pixel inside the ", cols, " x ", rows,
              " image, got x=", x, ", y=", y);
  return {y, x};
}

nlohmann::ordered_json grasp_json(const Grasp& g) {
  nlohmann::ordered_json corners = nlohmann::ordered_json::array();
  for (const PointRC& p : g.to_rect().pts) corners.push_back({p.r, p.c});
  return {{"center_xy", {g.center.c, g.center.r}},
          {"center_rc", {g.center.r, g.center.c}},
          {"angle", g.angle},
          {"angle_deg", g.angle * 180.0 / M_PI},
          {"opening_px", g.length},
          {"jaw_px", g.width},
          {"quality", g.quality},
          {"corners_rc", corners}};
}

int run_predict(const PredictArgs& a) {
  for (const auto& [flag, file] : {std::pair{"--checkpoint", a.checkpoint}, {"--rgb", a.rgb}, {"--depth", a.depth}})
    GRASP_CHECK(file.empty() || fs::is_regular_file(file), flag, ": expected an existing file, got '", file, "'");
  GRASP_CHECK(a.top_k >= 1, "--top-k: expected at least 1, got ", a.top_k);
  GRASP_CHECK(a.min_distance >= 1, "--min-distance: expected at least 1 pixel, got ", a.min_distance);
  GRASP_CHECK(a.camera.empty() == a.robot.empty(), "--camera and --robot: expected both or neither, got only ",
              a.camera.empty() ? "--robot" : "--camera");

  nn::ModelOverrides overrides;
  if (!a.arch.empty()) overrides.arch = a.arch;
  if (a.channel_size > 0) overrides.channel_size = a.channel_size;
  if (a.input_channels > 0) overrides.input_channels = a.input_channels;
  const auto model = nn::load_model(a.checkpoint, overrides);
  // An RGB-only model (RGI-NNet, GI-NNet RGB) predicts from colour alone; the 3-D plan needs depth.
  GRASP_CHECK(!a.depth.empty() || model->config.input_channels == 3, "--depth: model '", model->config.arch, "' of ",
              a.checkpoint, " takes ", model->config.input_channels, " input channels (",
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
  const cv::Mat rgb = data::read_rgb_image(a.rgb, &note);
  if (!note.empty()) warnings.push_back(note);
  cv::Mat depth = a.depth.empty() ? cv::Mat() : data::read_depth_image(a.depth);
  GRASP_CHECK(depth.empty() || rgb.size() == depth.size(), "--rgb ", a.rgb, " and --depth ", a.depth,
              ": expected the same size, got ", rgb.cols, " x ", rgb.rows, " and ", depth.cols, " x ", depth.rows);
  if (model->config.input_channels == 3) {
    depth = cv::Mat();  // an RGB-only network reads no depth (the plan reads the file itself)
  } else {
    note = data::repair_depth(depth, a.depth, a.min_valid_depth);
    if (!note.empty()) warnings.push_back(note);
  }
  for (const auto& w : warnings) std::fprintf(stderr, "predict: warning: %s\n", w.c_str());
  const PointRC center = parse_crop_center(a.crop, rgb.rows, rgb.cols);

  eval::EvalOptions opts;
  opts.detect.peaks.num_peaks = a.top_k;
  opts.detect.peaks.min_distance = a.min_distance;
  opts.detect.peaks.threshold_abs = a.threshold;
  opts.post.smooth_cos_sin = a.smooth_angle;
  const eval::PredictResult p = eval::predict_grasps(*model, rgb, depth, center, opts);

  if (!a.save_input.empty()) {
    const auto& x = p.crop.input;  // [C, S, S], what the network read
    write_file_atomic(a.save_input, x.data(), x.size() * sizeof(float));
    std::printf("predict: wrote the network input [1, %d, %d, %d] (float32, little-endian, row-major) to %s\n",
                p.crop.channels, p.crop.size, p.crop.size, a.save_input.c_str());
  }
  std::printf("%s: %d x %d, crop %d at top %d, left %d; %s forward %.1f ms\n", a.rgb.c_str(), rgb.cols, rgb.rows,
              p.crop.size, p.crop.top, p.crop.left, model->config.arch.c_str(), p.forward_ms);
  if (p.grasps.empty()) {
    std::printf("no grasp: no quality peak above %.3g\n", a.threshold);
  } else {
    std::printf("| rank | x (col) | y (row) | angle deg | opening px | jaw px | quality |\n");
    std::printf("|---:|---:|---:|---:|---:|---:|---:|\n");
    for (size_t i = 0; i < p.grasps.size(); ++i) {
      const Grasp& g = p.grasps[i];
      std::printf("| %zu | %.0f | %.0f | %.1f | %.1f | %.1f | %.3f |\n", i + 1, g.center.c, g.center.r,
                  g.angle * 180.0 / M_PI, g.length, g.width, g.quality);
    }
  }

  nlohmann::ordered_json j;
  j["checkpoint"] = a.checkpoint;
  j["arch"] = model->config.arch;
  j["input_channels"] = model->config.input_channels;
  j["rgb"] = a.rgb;
  j["depth"] = a.depth.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(a.depth);
  j["image_size"] = {{"rows", rgb.rows}, {"cols", rgb.cols}};
  j["crop"] = {{"top", p.crop.top}, {"left", p.crop.left}, {"size", p.crop.size}};
  j["forward_ms"] = p.forward_ms;
  if (!warnings.empty()) j["warnings"] = warnings;
  j["grasps"] = nlohmann::ordered_json::array();
  for (const Grasp& g : p.grasps) j["grasps"].push_back(grasp_json(g));

  std::string plan_failure;
  if (robot_model) {
    if (p.grasps.empty()) {
      plan_failure = "no grasp to plan (no quality peak above the threshold)";
      j["plan"] = nullptr;
    } else {
      const Grasp& best = p.grasps.front();
      const robot::ImageGrasp image_grasp{best.center.c, best.center.r, best.angle, best.length};
      const robot::PlanResult plan =
          robot::plan_grasp(*robot_model, *camera, robot::read_depth_image(a.depth), image_grasp);
      j["plan"] = robot::to_json(plan);
      std::printf("plan: %s%s%s\n", robot::to_string(plan.status), plan.ok() ? "" : ": ", plan.reason.c_str());
      if (!plan.ok()) plan_failure = plan.reason;
    }
  }

  if (!a.json.empty()) {
    const std::string text = j.dump(2) + "\n";
    write_file_atomic(a.json, text.data(), text.size());
  }
  if (!a.vis.empty()) {
    // The crop-frame panel: grasps shifted back into crop pixels.
    std::vector<Grasp> in_crop = p.grasps;
    for (Grasp& g : in_crop) g.center = {g.center.r - p.crop.top, g.center.c - p.crop.left};
    eval::PanelOptions panel;
    panel.title = fs::path(a.rgb).filename().string() + "  crop top " + std::to_string(p.crop.top) + " left " +
                  std::to_string(p.crop.left);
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
       sub.add_option("--checkpoint", a->checkpoint, "Model weights (safetensors, or a PyTorch file: torch.save zip or legacy)")->required();
       sub.add_option("--arch", a->arch, "Architecture (ginnet, grconvnet, ggcnn, rginnet); default: metadata, else parameter names");
       sub.add_option("--channel-size", a->channel_size, "Channel size (default: from the weights)");
       sub.add_option("--input-channels", a->input_channels, "Input channels 1/3/4 (default: from the weights)");
       sub.add_option("--rgb", a->rgb, "RGB image (PNG)")->required();
       sub.add_option("--depth", a->depth,
                      "Depth image (float32 TIFF in metres, or 16-bit PNG in mm); not needed by RGB-only models "
                      "unless --robot plans the grasp");
       sub.add_option("--crop", a->crop, "224 crop centred at the image centre ('center') or at pixel 'x,y'")
           ->capture_default_str();
       sub.add_option("--top-k", a->top_k, "Number of grasps to report")->capture_default_str();
       sub.add_option("--min-distance", a->min_distance, "Peak search window half-size and border (px)")
           ->capture_default_str();
       sub.add_option("--threshold", a->threshold, "Quality peak threshold (strict)")->capture_default_str();
       sub.add_option("--min-valid-depth", a->min_valid_depth,
                      "Refuse a depth image with fewer valid pixels (finite, >= 0) than this fraction; missing pixels of "
                      "another are filled (a warning says so)")
           ->capture_default_str();
       sub.add_flag("--smooth-angle", a->smooth_angle, "Blur cos/sin before atan2 (no wrap-around artefact)");
       sub.add_option("--vis", a->vis, "Write a PNG of the crop with the grasps and the maps");
       sub.add_option("--json", a->json, "Write the grasps (and the plan) as JSON");
       sub.add_option("--save-input", a->save_input,
                      "Write the network input [1, C, 224, 224] as raw float32 (e.g. for an exported ONNX model)");
       sub.add_option("--camera", a->camera, "Camera YAML: plan the best grasp (needs --robot)");
       sub.add_option("--robot", a->robot, "Robot YAML: plan the best grasp (needs --camera)");
       grasp::cli::add_precision_option(sub, a->precision);
       return [a] {
         grasp::cli::apply_precision(a->precision);
         return run_predict(*a);
       };
     }});

}  // namespace
