// Picks the convolution algorithm per geometry (cost model) and forwards the public kernels to it.
#include <algorithm>
#include <atomic>

#include "autograd/kernels/conv.h"

namespace grasp::kernels {
namespace {

std::atomic<ConvAlgo> g_forced{ConvAlgo::Auto};

// FFT only for kernels of at least this size, and only when the model says it is clearly cheaper.
constexpr int kFftMinKernel = 5;
constexpr double kFftMargin = 0.7;

}  // namespace

bool fft_supports(const ConvGeom& g) { return g.stride_h == 1 && g.stride_w == 1; }

void set_conv_algo(ConvAlgo algo) { g_forced.store(algo); }

ConvAlgo choose_conv_algo(const ConvGeom& g) {
  const ConvAlgo forced = g_forced.load();
  if (forced == ConvAlgo::Gemm) return ConvAlgo::Gemm;
  if (!fft_supports(g)) return ConvAlgo::Gemm;
  if (forced == ConvAlgo::Fft) return ConvAlgo::Fft;
  if (std::max(g.kH, g.kW) < kFftMinKernel) return ConvAlgo::Gemm;
  const double fft_ns = fft::estimated_ns(g, fft::choose_tile(g));
  return fft_ns < kFftMargin * fft::estimated_gemm_ns(g) ? ConvAlgo::Fft : ConvAlgo::Gemm;
}

void conv2d_forward(const ConvGeom& g, const float* x, const float* w, const float* bias, float* y) {
  if (choose_conv_algo(g) == ConvAlgo::Fft) fft::conv2d_forward(g, x, w, bias, y);
  else gemm::conv2d_forward(g, x, w, bias, y);
}

void conv2d_backward_input(const ConvGeom& g, const float* gy, const float* w, float* gx) {
  if (choose_conv_algo(g) == ConvAlgo::Fft) fft::conv2d_backward_input(g, gy, w, gx);
  else gemm::conv2d_backward_input(g, gy, w, gx);
}

void conv2d_backward_weight(const ConvGeom& g, const float* x, const float* gy, float* gw, float* gbias) {
  if (choose_conv_algo(g) == ConvAlgo::Fft) fft::conv2d_backward_weight(g, x, gy, gw, gbias);
  else gemm::conv2d_backward_weight(g, x, gy, gw, gbias);
}

}  // namespace grasp::kernels
