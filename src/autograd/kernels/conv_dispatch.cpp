// Picks the convolution algorithm per geometry (cost model, measured rules) and forwards the kernels to it.
#include <algorithm>
#include <atomic>
#include <chrono>

#include "autograd/kernels/conv.h"

namespace grasp::kernels {
namespace {

std::atomic<ConvAlgo> g_forced{ConvAlgo::Auto};
std::atomic<double> g_flops{0.0};

void count(const ConvGeom& g) { g_flops.fetch_add(g.flops(), std::memory_order_relaxed); }

// FFT only for kernels of at least this size, and only when the model says it is cheaper with a
// margin (measured at batch 8: 3x3 32 -> 68 and 128 -> 128 at 56x56, 5x5 8 -> 16 and both 9x9
// layers run 1.5-7x faster with FFT; 1x1 and 2x2 never win).
constexpr int kFftMinKernel = 3;
constexpr double kFftMargin = 0.9;
// Auto uses the direct path up to this many output channels (measured: 2x2 32 -> 1 heads 2-4x
// faster than GEMM, 1x1 128 -> 8 about 2x slower).
constexpr int kDirectMaxOutChannels = 4;

}  // namespace

bool fft_supports(const ConvGeom& g) { return g.stride_h == 1 && g.stride_w == 1; }

void set_conv_algo(ConvAlgo algo) { g_forced.store(algo); }

double conv_flops_dispatched() { return g_flops.load(std::memory_order_relaxed); }

ConvAlgo choose_conv_algo(const ConvGeom& g) {
  const ConvAlgo forced = g_forced.load();
  switch (forced) {
    case ConvAlgo::Gemm: return ConvAlgo::Gemm;
    case ConvAlgo::Fft: return fft_supports(g) ? ConvAlgo::Fft : ConvAlgo::Gemm;
    case ConvAlgo::Direct: return direct::supports(g) ? ConvAlgo::Direct : ConvAlgo::Gemm;
    case ConvAlgo::Auto: break;
  }
  if (fft_supports(g) && std::max(g.kH, g.kW) >= kFftMinKernel &&
      fft::estimated_ns(g, fft::choose_tile(g)) < kFftMargin * fft::estimated_gemm_ns(g))
    return ConvAlgo::Fft;
  // Direct beats im2col + a 1..4-row GEMM (the heads); 1x1 convs read x as the GEMM operand directly.
  const bool pointwise = g.kH == 1 && g.kW == 1 && g.pad_h == 0 && g.pad_w == 0;
  return direct::supports(g) && g.C_out <= kDirectMaxOutChannels && !pointwise ? ConvAlgo::Direct : ConvAlgo::Gemm;
}

namespace {
// Runs one kernel call, timed into the profile when it is on.
template <typename F>
void dispatch(ConvPass pass, const ConvGeom& g, ConvAlgo algo, F&& run) {
  if (!conv_profiling()) return run();
  const auto t0 = std::chrono::steady_clock::now();
  run();
  ConvCall c;
  c.pass = pass;
  c.algo = algo;
  c.geom = g;
  c.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  c.flops = executed_flops(algo, g);
  note_conv_call(c);
}
}  // namespace

void conv2d_forward(const ConvGeom& g, const float* x, const float* w, const float* bias, float* y) {
  count(g);
  const ConvAlgo algo = choose_conv_algo(g);
  dispatch(ConvPass::forward, g, algo, [&] {
    switch (algo) {
      case ConvAlgo::Fft: return fft::conv2d_forward(g, x, w, bias, y);
      case ConvAlgo::Direct: return direct::conv2d_forward(g, x, w, bias, y);
      default: return gemm::conv2d_forward(g, x, w, bias, y);
    }
  });
}

void conv2d_backward_input(const ConvGeom& g, const float* gy, const float* w, float* gx) {
  count(g);
  const ConvAlgo algo = choose_conv_algo(g);
  dispatch(ConvPass::input_grad, g, algo, [&] {
    switch (algo) {
      case ConvAlgo::Fft: return fft::conv2d_backward_input(g, gy, w, gx);
      case ConvAlgo::Direct: return direct::conv2d_backward_input(g, gy, w, gx);
      default: return gemm::conv2d_backward_input(g, gy, w, gx);
    }
  });
}

void conv2d_backward_weight(const ConvGeom& g, const float* x, const float* gy, float* gw, float* gbias) {
  count(g);
  ConvAlgo algo = choose_conv_algo(g);
  if (algo == ConvAlgo::Direct && !direct::supports_weight_grad(g)) algo = ConvAlgo::Gemm;
  dispatch(ConvPass::weight_grad, g, algo, [&] {
    switch (algo) {
      case ConvAlgo::Fft: return fft::conv2d_backward_weight(g, x, gy, gw, gbias);
      case ConvAlgo::Direct: return direct::conv2d_backward_weight(g, x, gy, gw, gbias);
      default: return gemm::conv2d_backward_weight(g, x, gy, gw, gbias);
    }
  });
}

}  // namespace grasp::kernels
