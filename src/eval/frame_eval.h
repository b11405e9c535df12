// Accuracy on whole frames as `grasp predict` frames them (its --crop mode), not the reference's
// crop around the labels: what a camera frame with the object anywhere gets.
#pragma once
#include <string>
#include <vector>

#include "data/dataset.h"
#include "eval/framing.h"

namespace grasp::eval {

struct FrameImageResult {
  std::string id;
  bool success = false;   // some of the top-k grasps has IoU > threshold with a label (angle within 30 deg)
  double max_iou = 0;
  int crop_top = 0, crop_left = 0;  // where the window the grasps came from was
};

struct FrameEvalResult {
  std::vector<FrameImageResult> images;
  int correct() const;
};

// Every image `ids` of `dataset` (its depth already repaired by the dataset) through predict_framed,
// scored against its labels in full-image pixels.
FrameEvalResult evaluate_frames(nn::GraspModel& model, const data::Dataset& dataset, const std::vector<size_t>& ids,
                                const Framing& framing, const EvalOptions& options, double iou_threshold);

}  // namespace grasp::eval
