// The grasp loss: sum of four smooth-L1 terms (quality, cos 2θ, sin 2θ, width), each returned for logging.
#pragma once
#include "nn/models/grasp_model.h"

namespace grasp::nn {

struct GraspLoss {
  Tensor total;                  // [] = pos + cos + sin + width
  Tensor pos, cos, sin, width;   // [] each
};

// pred: network outputs [N, 1, H, W] each; target [N, 4, H, W] = [pos, cos, sin, width].
// kind "smooth_l1" (beta) as the reference, or "mse" (GG-CNN's loss).
GraspLoss grasp_loss(const GraspOutput& pred, const Tensor& target, const std::string& kind = "smooth_l1",
                     float beta = 1.f);

}  // namespace grasp::nn
