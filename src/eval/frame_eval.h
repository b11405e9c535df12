// Accuracy on whole frames as `grasp predict` frames them (its --crop mode), not the reference's
// crop around the labels: what a camera frame with the object anywhere gets.
#pragma once
#include <string>
#include <vector>

#include "data/dataset.h"
#include "eval/predict_plan.h"

namespace grasp::eval {

struct FrameImageResult {
  std::string id;
  bool success = false;   // some of the top-k grasps has IoU > threshold with a label (angle within 30 deg)
  double max_iou = 0;
  int crop_top = 0, crop_left = 0;  // where the network's square was
};

struct FrameEvalResult {
  std::vector<FrameImageResult> images;
  int correct() const;
};

// Every image `ids` of `dataset` through predict_and_plan with `options` (no planner), scored against
// its labels in full-image pixels.
FrameEvalResult evaluate_frames(nn::GraspModel& model, const data::Dataset& dataset, const std::vector<size_t>& ids,
                                const FrameOptions& options, double iou_threshold);

}  // namespace grasp::eval
