// Losses with mean reduction: smooth L1 (Huber, beta) and mean squared error, optionally weighted per element.
#include <cmath>

#include "autograd/kernels/fixed_order_sum.h"
#include "autograd/node.h"
#include "autograd/ops.h"
#include "common/check.h"

namespace grasp::ag {

namespace {
// Loss = sum(w * f(pred - target)) / sum(w), w = 1 when `weight` is undefined (the plain mean);
// backward scales w * df(d) by g / sum(w) for pred and its negative for target. The weight is a
// constant (no gradient), broadcast-free: the same shape as pred.
template <typename F, typename DF>
Tensor pointwise_loss(const char* op, const Tensor& pred, const Tensor& target, const Tensor& weight, F f, DF df) {
  GRASP_CHECK(pred.shape() == target.shape(), op, ": prediction ", pred.shape(), " and target ", target.shape(),
              " must have the same shape");
  const bool weighted = weight.defined();
  GRASP_CHECK(!weighted || weight.shape() == pred.shape(), op, ": weight ", (weighted ? weight.shape() : Shape{}),
              " must have the prediction's shape ", pred.shape());
  GRASP_CHECK(!weighted || !weight.requires_grad(), op, ": the weight is a constant and takes no gradient");
  const int64_t n = pred.numel();
  GRASP_CHECK(n > 0, op, ": empty input");
  const float* pp = pred.data();
  const float* pt = target.data();
  const float* pw = weighted ? weight.data() : nullptr;
  // Fixed-order sums: the loss has the same bits on any number of threads.
  double s = 0, wsum = 0;
  if (weighted) {
    s = kernels::fixed_order_sum(n, [&](int64_t i) { return static_cast<double>(pw[i]) * f(pp[i] - pt[i]); });
    wsum = kernels::fixed_order_sum(n, [&](int64_t i) { return static_cast<double>(pw[i]); });
    GRASP_CHECK(wsum > 0, op, ": the weights sum to ", wsum, " (expected a positive sum)");
  } else {
    s = kernels::fixed_order_sum(n, [&](int64_t i) { return static_cast<double>(f(pp[i] - pt[i])); });
    wsum = static_cast<double>(n);
  }
  Tensor out = Tensor::scalar(static_cast<float>(s / wsum));
  const bool gp = pred.requires_grad(), gt = target.requires_grad();
  std::vector<Tensor> saved{pred.detach(), target.detach()};
  if (weighted) saved.push_back(weight.detach());
  return record(op, out, {pred, target}, std::move(saved),
                [df, n, wsum, gp, gt](Node& node, const Tensor& g) -> std::vector<Tensor> {
                  const float scale = static_cast<float>(g.item() / wsum);
                  Tensor d = Tensor::empty(node.saved[0].shape());
                  const float* a = node.saved[0].data();
                  const float* b = node.saved[1].data();
                  const float* w = node.saved.size() > 2 ? node.saved[2].data() : nullptr;
                  float* pd = d.data();
#pragma omp parallel for if (n > (1 << 15))
                  for (int64_t i = 0; i < n; ++i) pd[i] = (w ? w[i] * scale : scale) * df(a[i] - b[i]);
                  return {gp ? d : Tensor(), gt ? neg(d) : Tensor()};
                });
}
}  // namespace

Tensor smooth_l1_loss(const Tensor& pred, const Tensor& target, float beta, const Tensor& weight) {
  GRASP_CHECK(beta > 0.f, "smooth_l1_loss: beta must be positive, got ", beta);
  return pointwise_loss(
      "smooth_l1_loss", pred, target, weight,
      [beta](float d) {
        const float a = std::fabs(d);
        return a < beta ? 0.5 * d * d / beta : a - 0.5 * beta;
      },
      [beta](float d) { return std::fabs(d) < beta ? d / beta : (d > 0 ? 1.f : -1.f); });
}

Tensor mse_loss(const Tensor& pred, const Tensor& target, const Tensor& weight) {
  return pointwise_loss(
      "mse_loss", pred, target, weight, [](float d) { return static_cast<double>(d) * d; }, [](float d) { return 2.f * d; });
}

}  // namespace grasp::ag
