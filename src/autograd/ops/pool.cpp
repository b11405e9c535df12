// max_pool2d with argmax indices saved for the backward scatter.
#include <limits>
#include <memory>

#include "autograd/node.h"
#include "autograd/ops.h"
#include "common/check.h"

namespace grasp::ag {

Tensor max_pool2d(const Tensor& x, int kernel, int stride, int padding) {
  GRASP_CHECK(x.dim() == 4, "max_pool2d: input should be [N, C, H, W], got ", x.shape());
  GRASP_CHECK(kernel >= 1 && stride >= 1 && padding >= 0 && 2 * padding <= kernel,
              "max_pool2d: need kernel >= 1, stride >= 1, 0 <= padding <= kernel/2, got kernel ", kernel, ", stride ",
              stride, ", padding ", padding);
  const int64_t n = x.size(0), c = x.size(1), h = x.size(2), w = x.size(3);
  const int64_t ho = (h + 2 * padding - kernel) / stride + 1, wo = (w + 2 * padding - kernel) / stride + 1;
  GRASP_CHECK(ho > 0 && wo > 0, "max_pool2d: kernel ", kernel, " larger than the padded input ", x.shape());
  Tensor y = Tensor::empty({n, c, ho, wo});
  auto argmax = std::make_shared<std::vector<int32_t>>(static_cast<size_t>(n * c * ho * wo));
  const float* px = x.data();
  float* py = y.data();
#pragma omp parallel for schedule(static)
  for (int64_t plane = 0; plane < n * c; ++plane) {
    const float* xp = px + plane * h * w;
    float* yp = py + plane * ho * wo;
    int32_t* ap = argmax->data() + plane * ho * wo;
    for (int64_t oy = 0; oy < ho; ++oy)
      for (int64_t ox = 0; ox < wo; ++ox) {
        float best = -std::numeric_limits<float>::infinity();
        int32_t best_i = -1;
        for (int64_t ky = 0; ky < kernel; ++ky) {
          const int64_t iy = oy * stride - padding + ky;
          if (iy < 0 || iy >= h) continue;
          for (int64_t kx = 0; kx < kernel; ++kx) {
            const int64_t ix = ox * stride - padding + kx;
            if (ix < 0 || ix >= w) continue;
            const float v = xp[iy * w + ix];
            if (v > best || best_i < 0 || std::isnan(v)) {
              best = v;
              best_i = static_cast<int32_t>(iy * w + ix);
            }
          }
        }
        yp[oy * wo + ox] = best;
        ap[oy * wo + ox] = best_i;
      }
  }
  const Shape in_shape = x.shape();
  return record("max_pool2d", y, {x}, {}, [in_shape, argmax, ho, wo, h, w](Node&, const Tensor& g) -> std::vector<Tensor> {
    Tensor gx = Tensor::zeros(in_shape);
    const float* pg = g.data();
    float* pgx = gx.data();
    const int64_t planes = in_shape[0] * in_shape[1];
#pragma omp parallel for schedule(static)
    for (int64_t plane = 0; plane < planes; ++plane) {
      const int32_t* ap = argmax->data() + plane * ho * wo;
      const float* gp = pg + plane * ho * wo;
      float* gxp = pgx + plane * h * w;
      for (int64_t i = 0; i < ho * wo; ++i) gxp[ap[i]] += gp[i];
    }
    return {gx};
  });
}

}  // namespace grasp::ag
