// max_pool2d with each window's argmax saved (one byte) for the backward scatter.
#include <limits>
#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>
#include <cstdint>

#include "autograd/node.h"
#include "autograd/ops.h"
#include "common/check.h"

namespace grasp::ag {

namespace {

struct PoolGeom {
  int64_t n, c, h, w, ho, wo;
  int kernel, stride, padding;
};

// Max of one window of plane xp and its offset ky * kernel + kx in the window; the first max
// wins, NaN propagates (as PyTorch). Window bounds are clipped once, not per element.
inline float window_max(const float* xp, const PoolGeom& g, int64_t oy, int64_t ox, uint8_t* where) {
  const int64_t y0 = oy * g.stride - g.padding, x0 = ox * g.stride - g.padding;
  const int64_t ky0 = std::max<int64_t>(0, -y0), ky1 = std::min<int64_t>(g.kernel, g.h - y0);
  const int64_t kx0 = std::max<int64_t>(0, -x0), kx1 = std::min<int64_t>(g.kernel, g.w - x0);
  float best = xp[(y0 + ky0) * g.w + x0 + kx0];
  int64_t best_k = ky0 * g.kernel + kx0;
  for (int64_t ky = ky0; ky < ky1; ++ky) {
    const float* row = xp + (y0 + ky) * g.w + x0;
    for (int64_t kx = kx0; kx < kx1; ++kx) {
      const float v = row[kx];
      if (v > best || std::isnan(v)) {
        best = v;
        best_k = ky * g.kernel + kx;
      }
    }
  }
  *where = static_cast<uint8_t>(best_k);
  return best;
}

}  // namespace

// The window offset of each max is saved as one byte (kernel <= 16), a quarter of an int32 index.
Tensor max_pool2d(const Tensor& x, int kernel, int stride, int padding) {
  GRASP_CHECK(x.dim() == 4, "max_pool2d: input should be [N, C, H, W], got ", x.shape());
  GRASP_CHECK(kernel >= 1 && kernel <= 16 && stride >= 1 && padding >= 0 && 2 * padding <= kernel,
              "max_pool2d: need 1 <= kernel <= 16, stride >= 1, 0 <= padding <= kernel/2, got kernel ", kernel,
              ", stride ", stride, ", padding ", padding);
  PoolGeom g{x.size(0), x.size(1), x.size(2), x.size(3), 0, 0, kernel, stride, padding};
  g.ho = (g.h + 2 * padding - kernel) / stride + 1;
  g.wo = (g.w + 2 * padding - kernel) / stride + 1;
  GRASP_CHECK(g.ho > 0 && g.wo > 0, "max_pool2d: kernel ", kernel, " larger than the padded input ", x.shape());
  Tensor y = Tensor::empty({g.n, g.c, g.ho, g.wo});
  const bool grad = needs_grad({x});
  const int64_t outputs = g.n * g.c * g.ho * g.wo;
  auto argmax = std::make_shared<std::vector<uint8_t>>(grad ? static_cast<size_t>(outputs) : 0);
  const float* px = x.data();
  float* py = y.data();
#pragma omp parallel for schedule(static)
  for (int64_t plane = 0; plane < g.n * g.c; ++plane) {
    const float* xp = px + plane * g.h * g.w;
    float* yp = py + plane * g.ho * g.wo;
    uint8_t scratch = 0;
    uint8_t* ap = grad ? argmax->data() + plane * g.ho * g.wo : nullptr;
    for (int64_t oy = 0; oy < g.ho; ++oy)
      for (int64_t ox = 0; ox < g.wo; ++ox) {
        const int64_t o = oy * g.wo + ox;
        yp[o] = window_max(xp, g, oy, ox, ap ? ap + o : &scratch);
      }
  }
  if (!grad) return y;
  return record("max_pool2d", y, {x}, {}, [g, argmax](Node&, const Tensor& gy) -> std::vector<Tensor> {
    Tensor gx = Tensor::zeros({g.n, g.c, g.h, g.w});
    const float* pg = gy.data();
    float* pgx = gx.data();
#pragma omp parallel for schedule(static)
    for (int64_t plane = 0; plane < g.n * g.c; ++plane) {
      const uint8_t* ap = argmax->data() + plane * g.ho * g.wo;
      const float* gp = pg + plane * g.ho * g.wo;
      float* gxp = pgx + plane * g.h * g.w;
      for (int64_t oy = 0; oy < g.ho; ++oy)
        for (int64_t ox = 0; ox < g.wo; ++ox) {
          const int64_t k = ap[oy * g.wo + ox];
          const int64_t iy = oy * g.stride - g.padding + k / g.kernel, ix = ox * g.stride - g.padding + k % g.kernel;
          gxp[iy * g.w + ix] += gp[oy * g.wo + ox];
        }
    }
    return {gx};
  });
}

}  // namespace grasp::ag
