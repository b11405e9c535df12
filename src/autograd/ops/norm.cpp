// Fused 2-d batch normalisation: forward, running-statistics update and backward in single loops.
#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "autograd/data_parallel.h"
#include "autograd/kernels/chunked_sum.h"
#include "autograd/node.h"
#include "autograd/ops.h"
#include "autograd/trace.h"
#include "common/check.h"

namespace grasp::ag {

Tensor batch_norm2d(const Tensor& x, const Tensor& weight, const Tensor& bias, Tensor running_mean, Tensor running_var,
                    BatchNormOptions o) {
  GRASP_CHECK(x.dim() == 4, "batch_norm2d: input should be [N, C, H, W], got ", x.shape());
  const int64_t n = x.size(0), c = x.size(1), hw = x.size(2) * x.size(3), m = n * hw;
  for (const Tensor* t : std::initializer_list<const Tensor*>{&weight, &bias, &running_mean, &running_var})
    GRASP_CHECK(t->defined() && t->dim() == 1 && t->size(0) == c, "batch_norm2d: input ", x.shape(), " has ", c,
                " channels, but a parameter/statistic has shape ", t->defined() ? t->shape() : Shape{});
  GRASP_CHECK(!o.training || m > 1, "batch_norm2d: training needs more than one value per channel, got input ",
              x.shape());
  auto mean = std::make_shared<std::vector<float>>(c);
  auto invstd = std::make_shared<std::vector<float>>(c);
  auto affine = std::make_shared<std::vector<kernels::ReluAfter>>(c);  // y = fma(x, scale, shift) per channel
  const float* px = x.data();
  const float *pw = weight.data(), *pb = bias.data();
  float *prm = running_mean.data(), *prv = running_var.data();
  Tensor y = Tensor::empty(x.shape());
  float* py = y.data();
  // Synchronised batch norm (data-parallel training): the statistics of the global batch, from
  // the count, sums and sums of squares of every process (in double: no cancellation to fear).
  const SumAcrossProcesses sync = o.training ? data_parallel().sync_batch_norm : SumAcrossProcesses();
  std::vector<double> stats;  // [count, sum x [C], sum x^2 [C]], summed over the processes
  if (sync) {
    stats.assign(static_cast<size_t>(1 + 2 * c), 0.0);
    stats[0] = static_cast<double>(m);
#pragma omp parallel for schedule(static)
    for (int64_t ch = 0; ch < c; ++ch) {
      double s = 0, s2 = 0;
      for (int64_t i = 0; i < n; ++i) {
        const float* p = px + (i * c + ch) * hw;
        for (int64_t k = 0; k < hw; ++k) {
          s += p[k];
          s2 += static_cast<double>(p[k]) * p[k];  // E[x^2] - mu^2 cancels: kept in double
        }
      }
      stats[static_cast<size_t>(1 + ch)] = s;
      stats[static_cast<size_t>(1 + c + ch)] = s2;
    }
    sync(stats.data(), stats.size());
  }
  const double m_all = sync ? stats[0] : static_cast<double>(m);  // values per channel in the (global) batch
#pragma omp parallel for schedule(static)
  for (int64_t ch = 0; ch < c; ++ch) {
    double mu, var;
    if (o.training && sync) {
      mu = stats[static_cast<size_t>(1 + ch)] / m_all;
      var = std::max(stats[static_cast<size_t>(1 + c + ch)] / m_all - mu * mu, 0.0);
      prm[ch] = static_cast<float>((1.0 - o.momentum) * prm[ch] + o.momentum * mu);
      prv[ch] = static_cast<float>((1.0 - o.momentum) * prv[ch] + o.momentum * var * m_all / (m_all - 1));
    } else if (o.training) {
      double s = 0, s2 = 0;
      for (int64_t i = 0; i < n; ++i) s += kernels::chunked_sum(px + (i * c + ch) * hw, hw);
      mu = s / static_cast<double>(m);
      for (int64_t i = 0; i < n; ++i)
        s2 += kernels::chunked_squared_deviation(px + (i * c + ch) * hw, hw, static_cast<float>(mu));
      var = s2 / static_cast<double>(m);
      prm[ch] = static_cast<float>((1.0 - o.momentum) * prm[ch] + o.momentum * mu);
      prv[ch] = static_cast<float>((1.0 - o.momentum) * prv[ch] + o.momentum * var * m / (m - 1));
    } else {
      mu = prm[ch];
      var = prv[ch];
    }
    const float is = static_cast<float>(1.0 / std::sqrt(var + o.eps));
    (*mean)[ch] = static_cast<float>(mu);
    (*invstd)[ch] = is;
    const float scale = pw[ch] * is, shift = pb[ch] - static_cast<float>(mu) * scale;
    (*affine)[ch] = {scale, shift};
    // Explicit fma: the fused ReLU's backward recomputes its mask from x with the same rounding.
    for (int64_t i = 0; i < n; ++i) {
      const float* p = px + (i * c + ch) * hw;
      float* q = py + (i * c + ch) * hw;
      if (o.relu)
        for (int64_t k = 0; k < hw; ++k) q[k] = std::max(std::fma(p[k], scale, shift), 0.f);
      else
        for (int64_t k = 0; k < hw; ++k) q[k] = std::fma(p[k], scale, shift);
    }
  }
  const bool training = o.training, relu = o.relu;
  if (tracing())
    note_op("batch_norm2d", y, {x, weight, bias, running_mean, running_var},
            {{"eps", static_cast<double>(o.eps)}, {"momentum", static_cast<double>(o.momentum)},
             {"training", static_cast<int64_t>(o.training)}, {"relu", static_cast<int64_t>(o.relu)}});
  if (!needs_grad({x, weight, bias})) return y;
  // The ReLU's mask is recomputed from x (fma(x, scale, shift) > 0): y is neither kept nor read.
  return record("batch_norm2d", y, {x, weight, bias}, {x.detach(), weight.detach()},
                [mean, invstd, affine, n, c, hw, m_all, training, sync, relu](Node& node, const Tensor& g) -> std::vector<Tensor> {
                  const float* px = node.saved[0].data();
                  const float* pw = node.saved[1].data();
                  const float* pg = g.data();
                  Tensor gx = Tensor::empty(node.saved[0].shape());
                  Tensor gw = Tensor::empty({c});
                  Tensor gb = Tensor::empty({c});
                  float* pgx = gx.data();
                  // Channel ch of the input gradient from the (global batch's) sums of g and g * xhat.
                  auto input_gradient = [&](int64_t ch, double sg, double sgx) {
                    const float mu = (*mean)[ch], is = (*invstd)[ch];
                    const float wi = pw[ch] * is;
                    const float a = training ? static_cast<float>(sg / m_all) : 0.f;
                    const float b = training ? static_cast<float>(sgx / m_all) : 0.f;
                    for (int64_t i = 0; i < n; ++i) {
                      const float* p = px + (i * c + ch) * hw;
                      const float* q = pg + (i * c + ch) * hw;
                      float* r = pgx + (i * c + ch) * hw;
                      if (relu) {
                        const kernels::ReluAfter ra = (*affine)[ch];
                        for (int64_t k = 0; k < hw; ++k)
                          r[k] = wi * ((std::fma(p[k], ra.scale, ra.shift) > 0.f ? q[k] : 0.f) - a - (p[k] - mu) * is * b);
                      } else {
                        for (int64_t k = 0; k < hw; ++k) r[k] = wi * (q[k] - a - (p[k] - mu) * is * b);
                      }
                    }
                  };
                  // sum g and sum g * xhat per channel ([C] and [C]): this process's values are the
                  // weight and bias gradients (a data-parallel run's gradient allreduce sums them).
                  std::vector<double> sums(static_cast<size_t>(2 * c));
#pragma omp parallel for schedule(static)
                  for (int64_t ch = 0; ch < c; ++ch) {
                    const float mu = (*mean)[ch], is = (*invstd)[ch];
                    double sg = 0, sgx = 0;
                    for (int64_t i = 0; i < n; ++i) {
                      const float* p = px + (i * c + ch) * hw;
                      const float* q = pg + (i * c + ch) * hw;
                      const auto [a, b] = kernels::chunked_sum_and_centred_dot(q, p, hw, mu, is, relu ? &(*affine)[ch] : nullptr);
                      sg += a;
                      sgx += b;
                    }
                    sums[static_cast<size_t>(ch)] = sg;
                    sums[static_cast<size_t>(c + ch)] = sgx;
                    gw.data()[ch] = static_cast<float>(sgx);
                    gb.data()[ch] = static_cast<float>(sg);
                    if (!sync) input_gradient(ch, sg, sgx);  // while the channel is in cache
                  }
                  if (sync) {  // synchronised: the input gradient needs the sums over the global batch
                    sync(sums.data(), sums.size());
#pragma omp parallel for schedule(static)
                    for (int64_t ch = 0; ch < c; ++ch)
                      input_gradient(ch, sums[static_cast<size_t>(ch)], sums[static_cast<size_t>(c + ch)]);
                  }
                  return {gx, gw, gb};
                });
}

}  // namespace grasp::ag
