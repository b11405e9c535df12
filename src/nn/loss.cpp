// Grasp loss from the four output maps and the stacked target maps.
#include "nn/loss.h"

#include <cmath>

#include "common/check.h"

namespace grasp::nn {

namespace {
bool weighted(const GraspLossOptions& o, const std::vector<float>* image_weights) {
  return o.grasp_pixel_weight != 1.f || o.angle_width_on_grasps || image_weights != nullptr;
}
void check_image_weights(const Tensor& target, const std::vector<float>* w) {
  if (w == nullptr) return;
  GRASP_CHECK(static_cast<int64_t>(w->size()) == target.size(0), "grasp_loss: expected ", target.size(0),
              " image weights (one per image), got ", w->size());
  for (float x : *w) GRASP_CHECK(x >= 0.f && std::isfinite(x), "grasp_loss: expected image weights >= 0, got ", x);
}
}  // namespace

GraspLossDenominators grasp_loss_denominators(const Tensor& target, const GraspLossOptions& o,
                                              const std::vector<float>* image_weights) {
  GRASP_CHECK(target.dim() == 4 && target.size(1) == 4, "grasp_loss: target should be [N, 4, H, W], got ", target.shape());
  check_image_weights(target, image_weights);
  const int64_t plane = target.size(2) * target.size(3), pixels = target.size(0) * plane;
  if (!weighted(o, image_weights)) return {static_cast<double>(pixels), static_cast<double>(pixels)};
  GraspLossDenominators d;
  const float other = o.angle_width_on_grasps ? 0.f : 1.f;
  for (int64_t n = 0; n < target.size(0); ++n) {
    const float* q = target.data() + n * 4 * plane;  // channel 0: quality
    const double w = image_weights ? (*image_weights)[static_cast<size_t>(n)] : 1.0;
    double dq = 0, da = 0;
    for (int64_t i = 0; i < plane; ++i) {
      const bool grasp = q[i] > 0.f;
      dq += grasp ? o.grasp_pixel_weight : 1.f;
      da += grasp ? o.grasp_pixel_weight : other;
    }
    d.quality += w * dq;
    d.angle_width += w * da;
  }
  return d;
}

GraspLoss grasp_loss(const GraspOutput& pred, const Tensor& target, const GraspLossOptions& o,
                     const GraspLossDenominators* whole, const std::vector<float>* image_weights) {
  GRASP_CHECK(target.dim() == 4 && target.size(1) == 4, "grasp_loss: target should be [N, 4, H, W], got ", target.shape());
  check_image_weights(target, image_weights);
  GRASP_CHECK(o.kind == "smooth_l1" || o.kind == "mse", "grasp_loss: unknown loss '", o.kind,
              "' (expected smooth_l1 or mse)");
  GRASP_CHECK(o.grasp_pixel_weight > 0.f, "grasp_loss: grasp_pixel_weight must be positive, got ", o.grasp_pixel_weight);
  const Tensor quality = ag::slice(target, 1, 0, 1).detach();  // [N, 1, H, W]
  // Per-pixel weights [N, 1, H, W]: grasp pixels grasp_pixel_weight, others 1 (quality) and 1 or 0
  // (angle, width); undefined = the plain mean.
  Tensor w_quality, w_angle_width;
  int64_t grasp_pixels = 0;
  if (weighted(o, image_weights)) {
    w_quality = Tensor::empty(quality.shape());
    w_angle_width = Tensor::empty(quality.shape());
    const float* q = quality.data();
    float* wq = w_quality.data();
    float* wa = w_angle_width.data();
    const float other = o.angle_width_on_grasps ? 0.f : 1.f;
    const int64_t plane = quality.size(2) * quality.size(3);
    for (int64_t i = 0; i < quality.numel(); ++i) {
      const bool grasp = q[i] > 0.f;
      const float w = image_weights ? (*image_weights)[static_cast<size_t>(i / plane)] : 1.f;
      grasp_pixels += grasp && w > 0.f;
      wq[i] = w * (grasp ? o.grasp_pixel_weight : 1.f);
      wa[i] = w * (grasp ? o.grasp_pixel_weight : other);
    }
  }
  auto term = [&](const Tensor& p, int channel, const Tensor& w) {
    Tensor t = ag::slice(target, 1, channel, channel + 1);  // [N, 1, H, W]
    return o.kind == "mse" ? ag::mse_loss(p, t, w) : ag::smooth_l1_loss(p, t, o.beta, w);
  };
  GraspLoss l;
  l.pos = term(pred.pos, 0, w_quality);
  if (o.angle_width_on_grasps && grasp_pixels == 0) {
    // No grasp in the batch: nothing to learn for angle and width (zero loss, zero gradient).
    l.cos = ag::mul(term(pred.cos, 1, Tensor()), 0.f);
    l.sin = ag::mul(term(pred.sin, 2, Tensor()), 0.f);
    l.width = ag::mul(term(pred.width, 3, Tensor()), 0.f);
  } else {
    l.cos = term(pred.cos, 1, w_angle_width);
    l.sin = term(pred.sin, 2, w_angle_width);
    l.width = term(pred.width, 3, w_angle_width);
  }
  if (whole != nullptr) {  // this shard's share of the whole batch's means
    const GraspLossDenominators mine = grasp_loss_denominators(target, o, image_weights);
    auto share = [](double part, double all) { return static_cast<float>(all > 0 ? part / all : 0.0); };
    l.pos = ag::mul(l.pos, share(mine.quality, whole->quality));
    const float s = share(mine.angle_width, whole->angle_width);
    l.cos = ag::mul(l.cos, s);
    l.sin = ag::mul(l.sin, s);
    l.width = ag::mul(l.width, s);
  }
  l.total = ag::add(ag::add(l.pos, l.cos), ag::add(l.sin, l.width));
  return l;
}

}  // namespace grasp::nn
