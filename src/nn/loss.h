// The grasp loss: sum of four smooth-L1 terms (quality, cos 2θ, sin 2θ, width), each returned for logging.
#pragma once
#include <string>
#include <vector>

#include "nn/models/grasp_model.h"

namespace grasp::nn {

struct GraspLoss {
  Tensor total;                  // [] = pos + cos + sin + width
  Tensor pos, cos, sin, width;   // [] each
};

// The reference is kind smooth_l1, beta 1, grasp_pixel_weight 1, angle_width_on_grasps false: the
// plain mean of each term over every pixel. A "grasp pixel" is one whose quality target is > 0.
struct GraspLossOptions {
  std::string kind = "smooth_l1";    // smooth_l1 (Huber, beta) | mse (GG-CNN's loss)
  float beta = 1.f;
  // Weight of the grasp pixels against 1 for the others in every term (a weighted mean): with ~3 %
  // of the pixels inside a grasp rectangle the plain mean is dominated by the background.
  float grasp_pixel_weight = 1.f;
  // cos 2θ, sin 2θ and width are defined only where there is a grasp: learn them only there
  // instead of pulling them towards the 0 the target holds elsewhere (which shrinks the width
  // read at the quality peak).
  bool angle_width_on_grasps = false;
};

// What the terms' means divide by: the pixel weights' sums of the quality term and of the angle
// and width terms (the pixel count for a plain mean).
struct GraspLossDenominators {
  double quality = 0, angle_width = 0;
};
// image_weights (optional, one per image of the batch): every pixel weight of image n times image_weights[n]
// (self-training's pseudo-labelled images count less than labelled ones); the means stay weighted means.
GraspLossDenominators grasp_loss_denominators(const Tensor& target, const GraspLossOptions& options = {},
                                              const std::vector<float>* image_weights = nullptr);

// pred: network outputs [N, 1, H, W] each; target [N, 4, H, W] = [pos, cos, sin, width].
// With `whole` (the denominators of a whole batch this one is a shard of: data-parallel
// training), each term is this shard's share of the whole batch's weighted mean (its weighted sum
// over the whole batch's denominator), so that the shards' losses add up to the whole batch's.
GraspLoss grasp_loss(const GraspOutput& pred, const Tensor& target, const GraspLossOptions& options = {},
                     const GraspLossDenominators* whole = nullptr, const std::vector<float>* image_weights = nullptr);

}  // namespace grasp::nn
