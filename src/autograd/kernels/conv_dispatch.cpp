// Picks the convolution algorithm per geometry and forwards the public kernels to it.
#include <atomic>

#include "autograd/kernels/conv.h"

namespace grasp::kernels {
namespace {
std::atomic<ConvAlgo> g_forced{ConvAlgo::Auto};
}  // namespace

bool fft_supports(const ConvGeom& g) { return g.stride_h == 1 && g.stride_w == 1; }

void set_conv_algo(ConvAlgo algo) { g_forced.store(algo); }

ConvAlgo choose_conv_algo(const ConvGeom& g) {
  const ConvAlgo forced = g_forced.load();
  if (forced == ConvAlgo::Gemm) return ConvAlgo::Gemm;
  return ConvAlgo::Gemm;
}

void conv2d_forward(const ConvGeom& g, const float* x, const float* w, const float* bias, float* y) {
  gemm::conv2d_forward(g, x, w, bias, y);
}

void conv2d_backward_input(const ConvGeom& g, const float* gy, const float* w, float* gx) {
  gemm::conv2d_backward_input(g, gy, w, gx);
}

void conv2d_backward_weight(const ConvGeom& g, const float* x, const float* gy, float* gw, float* gbias) {
  gemm::conv2d_backward_weight(g, x, gy, gw, gbias);
}

}  // namespace grasp::kernels
