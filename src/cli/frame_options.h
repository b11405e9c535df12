// Command-line options shared by `grasp predict`, `grasp plan` and `grasp ros-node`: the model, the
// detection (crop, peaks, depth repair) and the arm plan, each added to a CLI11 subcommand in one call.
#pragma once
#include <CLI/CLI.hpp>
#include <cmath>
#include <memory>
#include <string>

#include "common/check.h"
#include "data/depth_validity.h"
#include "app/frame_settings.h"
#include "app/predict_plan.h"
#include "nn/checkpoint.h"
#include "robot/grasp_plan.h"
#include "robot/robot_model.h"
#include "robot/text_parse.h"

namespace grasp::cli {

// --checkpoint (required), --arch, --channel-size, --input-channels.
struct ModelArgs {
  std::string checkpoint, arch;
  int channel_size = 0, input_channels = 0;

  void add_to(CLI::App& sub) {
    sub.add_option("--checkpoint", checkpoint, "Model weights (safetensors, or a PyTorch file: torch.save zip or legacy)")
        ->required();
    sub.add_option("--arch", arch, "Architecture (ginnet, grconvnet, ggcnn, rginnet); default: metadata, else parameter names");
    sub.add_option("--channel-size", channel_size, "Channel size (default: from the weights)");
    sub.add_option("--input-channels", input_channels, "Input channels 1/3/4 (default: from the weights)");
  }
  std::shared_ptr<nn::GraspModel> load() const {
    nn::ModelOverrides overrides;
    if (!arch.empty()) overrides.arch = arch;
    if (channel_size > 0) overrides.channel_size = channel_size;
    if (input_channels > 0) overrides.input_channels = input_channels;
    return nn::load_model(checkpoint, overrides);
  }
};

// --crop, --top-k, --min-distance, --threshold, --min-valid-depth, --smooth-angle: app::FrameSettings as flags.
struct DetectArgs : app::FrameSettings {
  void add_to(CLI::App& sub, bool with_top_k = true) {
    sub.add_option("--crop", crop,
                   "How the network sees the frame: 'tiles' (crops overlapping by half, stitched: the object "
                   "anywhere), 'whole' (the whole frame at once), 'center' or 'x,y' (one crop there)")
        ->capture_default_str();
    sub.add_option("--crop-size", crop_size,
                   "Side of the square crop and of the tiles (224 as trained; 0 with center or x,y = the largest the "
                   "frame holds, a multiple of 32)")
        ->capture_default_str();
    sub.add_option("--scale", scale,
                   "Resize the frame by this factor first, so that objects appear at the size the network was "
                   "trained on (e.g. 0.5 for a camera twice as close or twice the resolution)")
        ->capture_default_str();
    if (with_top_k) sub.add_option("--top-k", top_k, "Number of grasps to report")->capture_default_str();
    sub.add_option("--min-distance", min_distance, "Peak search window half-size and border (px)")->capture_default_str();
    sub.add_option("--threshold", threshold, "Quality peak threshold (strict)")->capture_default_str();
    sub.add_option("--min-valid-depth", min_valid_depth,
                   "Refuse a depth image with fewer valid pixels (finite, >= 0) than this fraction; missing pixels of "
                   "another are filled (a warning says so)")
        ->capture_default_str();
    sub.add_flag("--smooth-angle", smooth_angle, "Blur cos/sin before atan2 (no wrap-around artefact)");
  }
  // Checks the values (grasp::Error naming the option) and returns the frame options.
  app::FrameOptions frame_options() const { return app::frame_options(*this); }
};

// --pregrasp-m, --depth-offset-m, --window-px, --budget-ms, --seed.
struct PlanArgs {
  double pregrasp_m = 0.10, depth_offset_m = 0.0, budget_ms = 5.0;
  int window_px = 5;
  std::string seed;

  void add_to(CLI::App& sub) {
    sub.add_option("--pregrasp-m", pregrasp_m, "Pre-grasp distance back along the approach (m)")->capture_default_str();
    sub.add_option("--depth-offset-m", depth_offset_m, "Tool frame this far beyond the observed surface (m)")
        ->capture_default_str();
    sub.add_option("--window-px", window_px, "Depth median window radius (px)")->capture_default_str();
    sub.add_option("--budget-ms", budget_ms, "IK time budget per solve (ms)")->capture_default_str();
    sub.add_option("--seed", seed, "IK seed joint values (default: YAML neutral)");
  }
  robot::PlanOptions plan_options(const robot::RobotModel& model) const {
    robot::PlanOptions opt;
    opt.pregrasp_distance_m = pregrasp_m;
    opt.grasp_depth_offset_m = depth_offset_m;
    opt.depth_window_radius_px = window_px;
    opt.ik.time_budget_ms = budget_ms;
    if (!seed.empty()) opt.seed = robot::parse_joint_vector(model, seed, "--seed");
    return opt;
  }
};

}  // namespace grasp::cli
