// Grasp loss from the four output maps and the stacked target maps.
#include "nn/loss.h"

#include "common/check.h"

namespace grasp::nn {

GraspLoss grasp_loss(const GraspOutput& pred, const Tensor& target, const std::string& kind, float beta) {
  GRASP_CHECK(target.dim() == 4 && target.size(1) == 4, "grasp_loss: target should be [N, 4, H, W], got ", target.shape());
  GRASP_CHECK(kind == "smooth_l1" || kind == "mse", "grasp_loss: unknown loss '", kind, "' (expected smooth_l1 or mse)");
  auto term = [&](const Tensor& p, int channel) {
    Tensor t = ag::slice(target, 1, channel, channel + 1);  // [N, 1, H, W]
    return kind == "mse" ? ag::mse_loss(p, t) : ag::smooth_l1_loss(p, t, beta);
  };
  GraspLoss l;
  l.pos = term(pred.pos, 0);
  l.cos = term(pred.cos, 1);
  l.sin = term(pred.sin, 2);
  l.width = term(pred.width, 3);
  l.total = ag::add(ag::add(l.pos, l.cos), ag::add(l.sin, l.width));
  return l;
}

}  // namespace grasp::nn
