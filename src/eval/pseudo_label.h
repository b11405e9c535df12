// Pseudo-labels: a trained model's confident grasps on unlabelled images, as rectangles (written in
// the Cornell format by data::format_cornell_rects), so that they can be inspected, corrected and trained on like real labels.
#pragma once
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "common/grasp.h"
#include "eval/framing.h"

namespace grasp::eval {

struct PseudoLabelOptions {
  Framing framing;     // how each image is read (grasp predict's default: tiles)
  EvalOptions detect;  // peaks: num_peaks = at most this many per image, min_distance, and
                       // threshold_abs = the quality a grasp must exceed
};

// The grasps of one image (rgb CV_8UC3 RGB; depth CV_32FC1 metres, empty for an RGB-only model)
// whose quality exceeds the threshold, strongest first, as rectangles in full-image pixels.
std::vector<GraspRect> pseudo_label_image(nn::GraspModel& model, const cv::Mat& rgb, const cv::Mat& depth,
                                          const PseudoLabelOptions& options);

}  // namespace grasp::eval
