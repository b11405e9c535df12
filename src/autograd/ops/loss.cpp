// Losses with mean reduction: smooth L1 (Huber, beta) and mean squared error.
#include <cmath>

#include "autograd/node.h"
#include "autograd/ops.h"
#include "common/check.h"

namespace grasp::ag {

namespace {
// Loss = mean(f(pred - target)); backward scales df(d) by g / n for pred and -g / n for target.
template <typename F, typename DF>
Tensor pointwise_loss(const char* op, const Tensor& pred, const Tensor& target, F f, DF df) {
  GRASP_CHECK(pred.shape() == target.shape(), op, ": prediction ", pred.shape(), " and target ", target.shape(),
              " must have the same shape");
  const int64_t n = pred.numel();
  GRASP_CHECK(n > 0, op, ": empty input");
  const float* pp = pred.data();
  const float* pt = target.data();
  double s = 0;
#pragma omp parallel for reduction(+ : s) if (n > (1 << 15))
  for (int64_t i = 0; i < n; ++i) s += f(pp[i] - pt[i]);
  Tensor out = Tensor::scalar(static_cast<float>(s / n));
  const bool gp = pred.requires_grad(), gt = target.requires_grad();
  return record(op, out, {pred, target}, {pred.detach(), target.detach()},
                [df, n, gp, gt](Node& node, const Tensor& g) -> std::vector<Tensor> {
                  const float scale = g.item() / static_cast<float>(n);
                  Tensor d = Tensor::empty(node.saved[0].shape());
                  const float* a = node.saved[0].data();
                  const float* b = node.saved[1].data();
                  float* pd = d.data();
#pragma omp parallel for if (n > (1 << 15))
                  for (int64_t i = 0; i < n; ++i) pd[i] = scale * df(a[i] - b[i]);
                  return {gp ? d : Tensor(), gt ? neg(d) : Tensor()};
                });
}
}  // namespace

Tensor smooth_l1_loss(const Tensor& pred, const Tensor& target, float beta) {
  GRASP_CHECK(beta > 0.f, "smooth_l1_loss: beta must be positive, got ", beta);
  return pointwise_loss(
      "smooth_l1_loss", pred, target,
      [beta](float d) {
        const float a = std::fabs(d);
        return a < beta ? 0.5 * d * d / beta : a - 0.5 * beta;
      },
      [beta](float d) { return std::fabs(d) < beta ? d / beta : (d > 0 ? 1.f : -1.f); });
}

Tensor mse_loss(const Tensor& pred, const Tensor& target) {
  return pointwise_loss(
      "mse_loss", pred, target, [](float d) { return static_cast<double>(d) * d; }, [](float d) { return 2.f * d; });
}

}  // namespace grasp::ag
