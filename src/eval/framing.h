// How a camera frame of any size is shown to the network, and the grasps found that way: a fixed
// square crop, the whole frame (fully convolutional, padded to the stride), or overlapping tiles
// stitched into whole-frame maps (the default: measured best on off-centre frames, docs/framing.md).
#pragma once
#include <string>

#include <opencv2/core.hpp>

#include "eval/eval_run.h"

namespace grasp::eval {

enum class FramingMode {
  kCrop,   // one crop_size square at the image centre or at a given pixel
  kWhole,  // the whole frame at once, padded (edges replicated) to a multiple of 32
  kTiles,  // crop_size tiles overlapping by half, each pixel's maps from the tile it is most central in
};

struct Framing {
  FramingMode mode = FramingMode::kTiles;
  bool at_center = true;  // kCrop: at the image centre, else at (x, y)
  double x = 0, y = 0;    // kCrop: column, row in full-image pixels
  int crop_size = 224;    // the square's side (kCrop, kTiles); 0 with kCrop = the largest square
  double scale = 1.0;     // the frame is resized by this first (objects at the size the network was trained on)
};

// "tiles", "whole", "center" or "x,y" (column,row) → a Framing; `option` names the flag in the
// messages. Throws grasp::Error (with a "did you mean") for anything else.
Framing parse_framing(const std::string& text, int crop_size, const std::string& option = "--crop");
// "tiles, 224 px", "whole", "center, 224 px" or "crop at x,y, 224 px".
std::string to_string(const Framing& framing);

// The stride every framed window is a multiple of (the deepest downsampling of the grasp networks).
constexpr int kFrameStride = 32;

// Frames rgb / depth (already repaired; empty for an RGB-only model) as `framing` says, runs the
// network and detects up to options.detect.peaks.num_peaks grasps in full-image pixels, strongest
// first. With a scale, the crop and maps are in resized pixels, the grasps in frame pixels. The result's crop is the window the answer came from (for kWhole and kTiles the whole
// frame, padding cut off) and its maps cover that window. `note` says how it was framed.
PredictResult predict_framed(nn::GraspModel& model, const cv::Mat& rgb, const cv::Mat& depth, const Framing& framing,
                             const EvalOptions& options, std::string* note = nullptr);

}  // namespace grasp::eval
