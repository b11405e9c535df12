// The detection settings of one frame as a user gives them (`grasp predict`'s flags, Python's keyword
// arguments), checked into FrameOptions in one place so every front end refuses the same values.
#pragma once
#include <string>

#include "app/predict_plan.h"
#include "data/depth_validity.h"

namespace grasp::app {

struct FrameSettings {
  std::string crop = "tiles";  // tiles | whole | center | x,y (eval::parse_framing)
  int top_k = 1, min_distance = 20, crop_size = 224;
  double threshold = 0.2, min_valid_depth = data::kDefaultMinValidDepth, scale = 1.0;
  bool smooth_angle = false;
};

// How the error messages name each setting: the CLI's flags by default, Python passes its argument names.
struct SettingNames {
  std::string crop = "--crop", top_k = "--top-k", min_distance = "--min-distance", scale = "--scale";
};

// Checks the values (grasp::Error naming the setting) and returns the frame options.
FrameOptions frame_options(const FrameSettings& settings, const SettingNames& names = {});

}  // namespace grasp::app
