// Inverted dropout with a seeded generator; the mask is saved for backward.
#include "autograd/node.h"
#include "autograd/ops.h"
#include "common/check.h"

namespace grasp::ag {

Tensor dropout(const Tensor& x, float p, bool training, std::mt19937_64& gen) {
  GRASP_CHECK(p >= 0.f && p < 1.f, "dropout: probability must be in [0, 1), got ", p);
  if (!training || p == 0.f) return x;
  Tensor mask = Tensor::empty(x.shape());  // 0 or 1/(1-p)
  std::bernoulli_distribution keep(1.0 - p);
  const float scale = 1.f / (1.f - p);
  float* pm = mask.data();
  for (int64_t i = 0; i < x.numel(); ++i) pm[i] = keep(gen) ? scale : 0.f;
  Tensor y = Tensor::empty(x.shape());
  const float* px = x.data();
  float* py = y.data();
  for (int64_t i = 0; i < x.numel(); ++i) py[i] = px[i] * pm[i];
  return record("dropout", y, {x}, {mask}, [](Node& node, const Tensor& g) -> std::vector<Tensor> {
    return {mul(g, node.saved[0])};
  });
}

}  // namespace grasp::ag
