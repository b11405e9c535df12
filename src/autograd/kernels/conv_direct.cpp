// Direct stride-1 convolution for few output channels (heads, 1x1 reductions): register-blocked, no im2col.
#include <omp.h>

#include <algorithm>
#include <cstring>
#include <vector>

#include "autograd/kernels/chunked_sum.h"
#include "autograd/kernels/conv.h"
#include "autograd/kernels/lane_vec.h"
#include "autograd/kernels/scratch.h"
#include "common/check.h"

namespace grasp::kernels::direct {
namespace {

using fft::detail::fmadd;
using fft::detail::hsum;
using fft::detail::load_range;
using fft::detail::masked_scale;
using fft::detail::splat;
using fft::detail::store_first;
using fft::detail::vec;
constexpr int kL = 16;
constexpr int kPrefetchRows = 2;

// Stride-1 correlation: out[n, oc, r, c] = bias[oc] + sum_{ic, kh, kw} K[oc, ic, kh, kw] *
// in[n, ic, r - pad_h + kh, c - pad_w + kw], the input zero outside [H, W].
struct Corr {
  int N, IC, H, W, OC, kH, kW, pad_h, pad_w, Ho, Wo;
};

// 16 input samples from `row` (length W) starting at column `start` (may stick out on either side).
inline vec load_row(const float* row, int W, int start) {
  if (start >= 0 && start + kL <= W) return load_range(row + start, 0, kL);
  const int lo = std::clamp(-start, 0, kL), hi = std::clamp(W - start, lo, kL);
  return hi > lo ? load_range(row + start, lo, hi) : splat(0.0f);
}

// Bits f .. f + 15 of a dropout plane of n bits as a lane mask; bits outside [0, n) read as clear.
inline unsigned window_bits(const uint8_t* plane, int64_t f, int64_t n) {
  if (f >= n || f <= -kL) return 0u;
  if (f < 0) return (window_bits(plane, 0, n) << -f) & 0xFFFFu;
  uint32_t w;
  std::memcpy(&w, plane + (f >> 3), sizeof(w));  // dropout_plane_bytes keeps 4 bytes of slack
  return (w >> (f & 7)) & 0xFFFFu;
}

// One output row r of OCB output channels starting at oc0, NB lane vectors of columns at a time.
// With Drop, output channel oc0 + o reads `in` through its dropout plane (InputDropout).
template <int OCB, int NB, bool Drop = false>
void corr_row(const Corr& c, const float* in, const float* K, const float* bias, float* out, int n, int oc0, int r,
              const InputDropout* d = nullptr) {
  const int kk = c.kH * c.kW;
  [[maybe_unused]] const uint8_t* plane[OCB] = {};
  [[maybe_unused]] vec scale{};
  [[maybe_unused]] const int64_t numel = int64_t(c.N) * c.IC * c.H * c.W;
  if constexpr (Drop) {
    for (int o = 0; o < OCB; ++o) plane[o] = d->planes[(oc0 + o) / (c.OC / d->count)];
    scale = splat(d->scale);
  }
  for (int ow0 = 0; ow0 < c.Wo; ow0 += NB * kL) {
    vec acc[OCB][NB];
    for (int o = 0; o < OCB; ++o)
      for (int b = 0; b < NB; ++b) acc[o][b] = splat(bias ? bias[oc0 + o] : 0.0f);
    for (int ic = 0; ic < c.IC; ++ic)
      for (int kh = 0; kh < c.kH; ++kh) {
        const int ih = r - c.pad_h + kh;
        if (ih < 0 || ih >= c.H) continue;
        const float* row = in + ((size_t(n) * c.IC + ic) * c.H + ih) * c.W;
        const float* k = K + (size_t(oc0) * c.IC + ic) * kk + kh * c.kW;
        // One stream per input channel is more than the hardware prefetcher follows: fetch the
        // part of the next rows the following output rows will read.
        if (ih + kPrefetchRows < c.H)
          for (int p = std::max(0, ow0 - c.pad_w); p < std::min(c.W, ow0 + NB * kL + c.kW); p += kL)
            __builtin_prefetch(row + kPrefetchRows * c.W + p);
        for (int kw = 0; kw < c.kW; ++kw) {
          vec v[NB];
          for (int b = 0; b < NB; ++b) v[b] = load_row(row, c.W, ow0 + b * kL - c.pad_w + kw);
          for (int o = 0; o < OCB; ++o) {
            const vec wv = splat(k[size_t(o) * c.IC * kk + kw]);
            for (int b = 0; b < NB; ++b) {
              if constexpr (Drop) {
                const int64_t f = (row - in) + ow0 + b * kL - c.pad_w + kw;
                acc[o][b] = fmadd(wv, masked_scale(v[b], window_bits(plane[o], f, numel), scale), acc[o][b]);
              } else {
                acc[o][b] = fmadd(wv, v[b], acc[o][b]);
              }
            }
          }
        }
      }
    for (int o = 0; o < OCB; ++o) {
      float* orow = out + ((size_t(n) * c.OC + oc0 + o) * c.Ho + r) * c.Wo;
      for (int b = 0; b < NB; ++b) {
        const int col = ow0 + b * kL;
        if (col < c.Wo) store_first(orow + col, acc[o][b], std::min(kL, c.Wo - col));
      }
    }
  }
}

// The input gradient under an InputDropout on the *output* side of the correlation: `in` is gy
// (input channel ic = the forward's output channel, whose plane is d->planes[ic / (IC / count)]),
// `out` is gx; each plane's channels are summed, then masked and scaled at the output position.
template <int OCB, int NB>
void corr_row_dropout_out(const Corr& c, const float* in, const float* K, float* out, int n, int oc0, int r,
                          const InputDropout& d) {
  const int kk = c.kH * c.kW, per_plane = c.IC / d.count;
  const int64_t numel = int64_t(c.N) * c.OC * c.Ho * c.Wo;
  const vec scale = splat(d.scale);
  for (int ow0 = 0; ow0 < c.Wo; ow0 += NB * kL) {
    vec acc[OCB][NB];
    for (int o = 0; o < OCB; ++o)
      for (int b = 0; b < NB; ++b) acc[o][b] = splat(0.0f);
    for (int pg = 0; pg < d.count; ++pg) {
      vec t[OCB][NB];
      for (int o = 0; o < OCB; ++o)
        for (int b = 0; b < NB; ++b) t[o][b] = splat(0.0f);
      for (int ic = pg * per_plane; ic < (pg + 1) * per_plane; ++ic)
        for (int kh = 0; kh < c.kH; ++kh) {
          const int ih = r - c.pad_h + kh;
          if (ih < 0 || ih >= c.H) continue;
          const float* row = in + ((size_t(n) * c.IC + ic) * c.H + ih) * c.W;
          const float* k = K + (size_t(oc0) * c.IC + ic) * kk + kh * c.kW;
          for (int kw = 0; kw < c.kW; ++kw) {
            vec v[NB];
            for (int b = 0; b < NB; ++b) v[b] = load_row(row, c.W, ow0 + b * kL - c.pad_w + kw);
            for (int o = 0; o < OCB; ++o) {
              const vec wv = splat(k[size_t(o) * c.IC * kk + kw]);
              for (int b = 0; b < NB; ++b) t[o][b] = fmadd(wv, v[b], t[o][b]);
            }
          }
        }
      for (int o = 0; o < OCB; ++o) {
        const int64_t f = ((int64_t(n) * c.OC + oc0 + o) * c.Ho + r) * c.Wo + ow0;
        for (int b = 0; b < NB; ++b)
          acc[o][b] = acc[o][b] + masked_scale(t[o][b], window_bits(d.planes[pg], f + b * kL, numel), scale);
      }
    }
    for (int o = 0; o < OCB; ++o) {
      float* orow = out + ((size_t(n) * c.OC + oc0 + o) * c.Ho + r) * c.Wo;
      for (int b = 0; b < NB; ++b) {
        const int col = ow0 + b * kL;
        if (col < c.Wo) store_first(orow + col, acc[o][b], std::min(kL, c.Wo - col));
      }
    }
  }
}

constexpr int kOCB = 4, kNB = 4, kDropNB = 2;  // the dropout row kernels hold twice the vectors

// Mode: plain correlation; Drop: the forward's input through `d`; DropOut: the output through `d`.
enum class Mode { Plain, Drop, DropOut };

template <Mode M, int OCB>
void row(const Corr& c, const float* in, const float* K, const float* bias, float* out, int n, int oc0, int r,
         const InputDropout* d) {
  if constexpr (M == Mode::Plain) corr_row<OCB, kNB>(c, in, K, bias, out, n, oc0, r);
  if constexpr (M == Mode::Drop) corr_row<OCB, kDropNB, true>(c, in, K, bias, out, n, oc0, r, d);
  if constexpr (M == Mode::DropOut) corr_row_dropout_out<OCB, kDropNB>(c, in, K, out, n, oc0, r, *d);
}

template <Mode M>
void correlate(const Corr& c, const float* in, const float* K, const float* bias, float* out,
               const InputDropout* d = nullptr) {
  const int groups = (c.OC + kOCB - 1) / kOCB;
  const long items = long(c.N) * groups * c.Ho;
#pragma omp parallel for schedule(static)
  for (long it = 0; it < items; ++it) {
    const int r = int(it % c.Ho), grp = int(it / c.Ho % groups), n = int(it / c.Ho / groups);
    const int oc0 = grp * kOCB, ocb = std::min(kOCB, c.OC - oc0);
    switch (ocb) {
      case 1: row<M, 1>(c, in, K, bias, out, n, oc0, r, d); break;
      case 2: row<M, 2>(c, in, K, bias, out, n, oc0, r, d); break;
      case 3: row<M, 3>(c, in, K, bias, out, n, oc0, r, d); break;
      default: row<M, kOCB>(c, in, K, bias, out, n, oc0, r, d); break;
    }
  }
}

// gw[co, ci, kh, kw] for one input channel ci, all CO x KH x KW taps held in registers; with a
// dropout `d`, output channel co reads x through its plane.
template <int CO, int KH, int KW>
void weight_grad_channel(const ConvGeom& g, const float* x, const float* gy, float* gw, int ci,
                         const InputDropout* d) {
  const int Ho = g.H_out(), Wo = g.W_out();
  const int64_t numel = int64_t(g.N) * g.C_in * g.H * g.W;
  const uint8_t* plane[CO] = {};
  const vec scale = splat(d ? d->scale : 1.0f);
  if (d)
    for (int o = 0; o < CO; ++o) plane[o] = d->planes[o / (g.C_out / d->count)];
  double total[CO][KH][KW] = {};
  for (int n = 0; n < g.N; ++n) {
    vec acc[CO][KH][KW];
    for (int o = 0; o < CO; ++o)
      for (int a = 0; a < KH; ++a)
        for (int b = 0; b < KW; ++b) acc[o][a][b] = splat(0.0f);
    const float* xp = x + (size_t(n) * g.C_in + ci) * g.H * g.W;
    for (int oh = 0; oh < Ho; ++oh)
      for (int ow0 = 0; ow0 < Wo; ow0 += kL) {
        vec gv[CO];
        for (int o = 0; o < CO; ++o) gv[o] = load_row(gy + ((size_t(n) * g.C_out + o) * Ho + oh) * Wo, Wo, ow0);
        for (int a = 0; a < KH; ++a) {
          const int ih = oh - g.pad_h + a;
          if (ih < 0 || ih >= g.H) continue;
          for (int b = 0; b < KW; ++b) {
            const vec xv = load_row(xp + size_t(ih) * g.W, g.W, ow0 - g.pad_w + b);
            if (d) {
              const int64_t f = (xp - x) + int64_t(ih) * g.W + ow0 - g.pad_w + b;
              for (int o = 0; o < CO; ++o)
                acc[o][a][b] = fmadd(gv[o], masked_scale(xv, window_bits(plane[o], f, numel), scale), acc[o][a][b]);
            } else {
              for (int o = 0; o < CO; ++o) acc[o][a][b] = fmadd(gv[o], xv, acc[o][a][b]);
            }
          }
        }
      }
    for (int o = 0; o < CO; ++o)
      for (int a = 0; a < KH; ++a)
        for (int b = 0; b < KW; ++b) total[o][a][b] += hsum(acc[o][a][b]);
  }
  for (int o = 0; o < CO; ++o)
    for (int a = 0; a < KH; ++a)
      for (int b = 0; b < KW; ++b) gw[((size_t(o) * g.C_in + ci) * KH + a) * KW + b] = float(total[o][a][b]);
}

using WeightGradFn = void (*)(const ConvGeom&, const float*, const float*, float*, int, const InputDropout*);

// The register-resident weight-gradient kernel for g, or null (more than 16 accumulators).
WeightGradFn weight_grad_fn(const ConvGeom& g) {
  if (g.kH == 1 && g.kW == 1) {
    static const WeightGradFn fns[8] = {&weight_grad_channel<1, 1, 1>, &weight_grad_channel<2, 1, 1>,
                                        &weight_grad_channel<3, 1, 1>, &weight_grad_channel<4, 1, 1>,
                                        &weight_grad_channel<5, 1, 1>, &weight_grad_channel<6, 1, 1>,
                                        &weight_grad_channel<7, 1, 1>, &weight_grad_channel<8, 1, 1>};
    return g.C_out <= 8 ? fns[g.C_out - 1] : nullptr;
  }
  if (g.kH == 2 && g.kW == 2) {
    static const WeightGradFn fns[4] = {&weight_grad_channel<1, 2, 2>, &weight_grad_channel<2, 2, 2>,
                                        &weight_grad_channel<3, 2, 2>, &weight_grad_channel<4, 2, 2>};
    return g.C_out <= 4 ? fns[g.C_out - 1] : nullptr;
  }
  if (g.kH == 3 && g.kW == 3 && g.C_out == 1) return &weight_grad_channel<1, 3, 3>;
  return nullptr;
}

}  // namespace

bool supports(const ConvGeom& g) { return g.stride_h == 1 && g.stride_w == 1 && g.C_out <= kMaxOutChannels; }

bool supports_weight_grad(const ConvGeom& g) { return supports(g) && weight_grad_fn(g) != nullptr; }

namespace {
void check_dropout(const ConvGeom& g, const InputDropout* d) {
  if (!d) return;
  GRASP_CHECK(d->planes && d->count >= 1 && g.C_out % d->count == 0, "direct conv: input dropout with ", d->count,
              " planes for ", g.C_out, " output channels (expected a divisor)");
}
}  // namespace

void conv2d_forward(const ConvGeom& g, const float* x, const float* w, const float* bias, float* y,
                    const InputDropout* dropout) {
  GRASP_CHECK(supports(g), "direct conv: expected stride 1 and at most ", kMaxOutChannels, " output channels, got ",
              g.C_out);
  check_dropout(g, dropout);
  const Corr c{g.N, g.C_in, g.H, g.W, g.C_out, g.kH, g.kW, g.pad_h, g.pad_w, g.H_out(), g.W_out()};
  if (dropout) correlate<Mode::Drop>(c, x, w, bias, y, dropout);
  else correlate<Mode::Plain>(c, x, w, bias, y);
}

void conv2d_backward_input(const ConvGeom& g, const float* gy, const float* w, float* gx,
                           const InputDropout* dropout) {
  GRASP_CHECK(supports(g), "direct conv: expected stride 1 and at most ", kMaxOutChannels, " output channels, got ",
              g.C_out);
  check_dropout(g, dropout);
  // gx = correlation of gy (padded by k - 1 - p) with the kernels rotated 180 degrees, C_in <-> C_out.
  const int kk = g.kH * g.kW;
  ScratchBuffer wt(size_t(g.C_out) * g.C_in * kk);
  for (int co = 0; co < g.C_out; ++co)
    for (int ci = 0; ci < g.C_in; ++ci)
      for (int i = 0; i < kk; ++i) wt[(size_t(ci) * g.C_out + co) * kk + i] = w[(size_t(co) * g.C_in + ci) * kk + kk - 1 - i];
  const Corr c{g.N, g.C_out, g.H_out(), g.W_out(), g.C_in, g.kH, g.kW, g.kH - 1 - g.pad_h, g.kW - 1 - g.pad_w, g.H, g.W};
  if (dropout) correlate<Mode::DropOut>(c, gy, wt.get(), nullptr, gx, dropout);
  else correlate<Mode::Plain>(c, gy, wt.get(), nullptr, gx);
}

void conv2d_backward_weight(const ConvGeom& g, const float* x, const float* gy, float* gw, float* gbias,
                            const InputDropout* dropout) {
  const WeightGradFn fn = supports(g) ? weight_grad_fn(g) : nullptr;
  GRASP_CHECK(fn != nullptr, "direct conv: no register-resident weight gradient for C_out ", g.C_out, ", kernel ",
              g.kH, "x", g.kW);
  check_dropout(g, dropout);
  const size_t HWo = size_t(g.H_out()) * g.W_out();
#pragma omp parallel
  {
#pragma omp for schedule(dynamic, 1)
    for (int ci = 0; ci < g.C_in; ++ci) fn(g, x, gy, gw, ci, dropout);
    if (gbias) {
#pragma omp for schedule(static)
      for (int co = 0; co < g.C_out; ++co) {
        double sum = 0.0;
        for (int n = 0; n < g.N; ++n) sum += chunked_sum(gy + (size_t(n) * g.C_out + co) * HWo, int64_t(HWo));
        gbias[co] = float(sum);
      }
    }
  }
}

}  // namespace grasp::kernels::direct
