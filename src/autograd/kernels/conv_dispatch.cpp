// Picks the convolution algorithm per geometry (cost model, measured rules) and forwards the kernels to it.
#include <algorithm>
#include <atomic>
#include <chrono>

#include "autograd/kernels/bgemm.h"
#include "autograd/kernels/conv.h"
#include "common/check.h"

namespace grasp::kernels {
namespace {

std::atomic<ConvAlgo> g_forced{ConvAlgo::Auto};
std::atomic<ConvPrecision> g_precision{ConvPrecision::fp32};
thread_local int t_precision = -1;  // this thread's ThreadConvPrecision (a ConvPrecision), -1 for none
std::atomic<double> g_flops{0.0};

void count(const ConvGeom& g) { g_flops.fetch_add(g.flops(), std::memory_order_relaxed); }

// FFT only for kernels of at least this size, and only when the model says it is cheaper with a
// margin (measured at batch 8: 3x3 32 -> 68 and 128 -> 128 at 56x56, 5x5 8 -> 16 and both 9x9
// layers run 1.5-7x faster with FFT; 1x1 and 2x2 never win).
constexpr int kFftMinKernel = 3;
constexpr double kFftMargin = 0.9;
// Under ConvPrecision::bf16 both paths are faster: the im2col GEMM about 1.7x (`conv_bench
// --benchmark_filter=TileGemm`, one thread at conv tile shapes: bgemm 304-361 GFLOP/s, sgemm
// 186-209), the FFT path less (its channel products ~2x, its float32 transforms not at all), so the
// model's fp32 estimates need another margin. Measured with bf16 FFT products, `conv_bench --benchmark_filter=
// '(conv1_|convT6|incep_3x3|incep_5x5).*(b8/bf16|gemm_bf16|fft_bf16)' --benchmark_repetitions=3`
// (2 threads; the model's FFT / fp32-GEMM estimate in brackets): batch 8 training passes, 9x9
// conv1 FFT 23.8 ms against bf16 GEMM 43.5 [0.40], 9x9 conv6 76 against 589 [0.14], 5x5 8 -> 16 at
// 56 px 1.03 against 2.39 [0.68], 3x3 32 -> 68 at 56 px 5.95-6.39 against 6.51-6.88 (medians of 5,
// twice) [0.80]. Batch 1 forward (inference): 3x3 32 -> 68 FFT 0.324 against 0.269 [1.31]; conv1
// 1.05 against 2.56 [0.52], conv6 3.7 against 24.8 [0.18]. A margin of 0.85 (the 3x3 on FFT at batch
// 8) left the whole bf16 step unchanged (`grasp bench --only ginnet_train_bf16`, three alternating
// pairs: 489 / 498 / 512 ms against 0.75's 493 / 497 / 511) and cost 16 MiB of peak memory: 0.75.
// Calibrated on GI-NNet's layers; other models' (e.g. GR-ConvNet's 3x3 128 -> 128 at 56 px, [0.60]) were not measured.
constexpr double kFftMarginBf16 = 0.75;
// Auto uses the direct path up to this many output channels (measured: 2x2 32 -> 1 heads 2-4x
// faster than GEMM, 1x1 128 -> 8 about 2x slower). In bf16 too (direct stays float32): the 2x2
// 32 -> 1 heads at 225 px, batch 8 training passes, direct 12.7 ms against bf16 GEMM 43.5; batch 1
// forward 0.57 against 1.04.
constexpr int kDirectMaxOutChannels = 4;

}  // namespace

bool fft_supports(const ConvGeom& g) { return g.stride_h == 1 && g.stride_w == 1; }

void set_conv_algo(ConvAlgo algo) { g_forced.store(algo); }

namespace {
void check_precision_supported(ConvPrecision precision) {
  GRASP_CHECK(precision != ConvPrecision::bf16 || cpu_has_bf16(),
              "precision bf16: this CPU has no AVX512_BF16 (the vdpbf16ps instruction bf16 convolutions run on); "
              "use precision fp32");
}
}  // namespace

void set_conv_precision(ConvPrecision precision) {
  check_precision_supported(precision);
  g_precision.store(precision);
}

ConvPrecision conv_precision() {
  return t_precision >= 0 ? static_cast<ConvPrecision>(t_precision) : g_precision.load(std::memory_order_relaxed);
}

const char* conv_precision_name(ConvPrecision precision) {
  return precision == ConvPrecision::bf16 ? "bf16" : "fp32";
}

ConvPrecision conv_precision_from_name(const std::string& name, const std::string& what) {
  if (name == "fp32") return ConvPrecision::fp32;
  if (name == "bf16") return ConvPrecision::bf16;
  GRASP_FAIL(what, ": expected fp32 or bf16, got '", name, "'");
}

ScopedConvPrecision::ScopedConvPrecision(ConvPrecision precision) : previous_(g_precision.load()) {
  set_conv_precision(precision);
}
ScopedConvPrecision::~ScopedConvPrecision() { g_precision.store(previous_); }

ThreadConvPrecision::ThreadConvPrecision(ConvPrecision precision) : previous_(t_precision) {
  check_precision_supported(precision);
  t_precision = static_cast<int>(precision);
}
ThreadConvPrecision::~ThreadConvPrecision() { t_precision = previous_; }

double conv_flops_dispatched() { return g_flops.load(std::memory_order_relaxed); }

ConvAlgo choose_conv_algo(const ConvGeom& g) {
  const ConvAlgo forced = g_forced.load();
  switch (forced) {
    case ConvAlgo::Gemm: return ConvAlgo::Gemm;
    case ConvAlgo::Fft: return fft_supports(g) ? ConvAlgo::Fft : ConvAlgo::Gemm;
    case ConvAlgo::Direct: return direct::supports(g) ? ConvAlgo::Direct : ConvAlgo::Gemm;
    case ConvAlgo::Auto: break;
  }
  const double margin = conv_precision() == ConvPrecision::bf16 ? kFftMarginBf16 : kFftMargin;
  if (fft_supports(g) && std::max(g.kH, g.kW) >= kFftMinKernel &&
      fft::estimated_ns(g, fft::choose_tile(g)) < margin * fft::estimated_gemm_ns(g))
    return ConvAlgo::Fft;
  // Direct beats im2col + a 1..4-row GEMM (the heads); 1x1 convs read x as the GEMM operand directly.
  const bool pointwise = g.kH == 1 && g.kW == 1 && g.pad_h == 0 && g.pad_w == 0;
  return direct::supports(g) && g.C_out <= kDirectMaxOutChannels && !pointwise ? ConvAlgo::Direct : ConvAlgo::Gemm;
}

namespace {
// Records one pass in the profile (shared_input: a weight gradient that reused x's transforms).
void note_pass(ConvPass pass, const ConvGeom& g, ConvAlgo algo, double seconds, bool shared_input = false) {
  ConvCall c;
  c.pass = pass;
  c.algo = algo;
  c.geom = g;
  c.seconds = seconds;
  c.shared_input = shared_input;
  c.flops = executed_flops(algo, g, shared_input);
  c.bf16 = algo != ConvAlgo::Direct && conv_precision() == ConvPrecision::bf16;
  note_conv_call(c);
}

// Runs one kernel call, timed into the profile when it is on.
template <typename F>
void dispatch(ConvPass pass, const ConvGeom& g, ConvAlgo algo, F&& run) {
  if (!conv_profiling()) return run();
  const auto t0 = std::chrono::steady_clock::now();
  run();
  note_pass(pass, g, algo, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
}
}  // namespace

size_t dropout_plane_bytes(int64_t numel) { return size_t((std::max<int64_t>(numel, 0) + 7) / 8) + 4; }

bool supports_input_dropout(const ConvGeom& g) {
  return choose_conv_algo(g) == ConvAlgo::Direct && direct::supports_weight_grad(g);
}

namespace {
// The algorithm for one pass: Direct whenever a dropout rides along (supports_input_dropout).
ConvAlgo algo_for(const ConvGeom& g, const InputDropout* dropout) {
  if (!dropout) return choose_conv_algo(g);
  GRASP_CHECK(supports_input_dropout(g), "conv: input dropout needs the direct path, which does not run this "
              "geometry (C_out ", g.C_out, ", kernel ", g.kH, "x", g.kW, ", stride ", g.stride_h, ")");
  return ConvAlgo::Direct;
}
}  // namespace

void conv2d_forward(const ConvGeom& g, const float* x, const float* w, const float* bias, float* y,
                    const InputDropout* dropout) {
  count(g);
  const ConvAlgo algo = algo_for(g, dropout);
  dispatch(ConvPass::forward, g, algo, [&] {
    switch (algo) {
      case ConvAlgo::Fft: return fft::conv2d_forward(g, x, w, bias, y);
      case ConvAlgo::Direct: return direct::conv2d_forward(g, x, w, bias, y, dropout);
      default: return gemm::conv2d_forward(g, x, w, bias, y);
    }
  });
}

void conv2d_backward_input(const ConvGeom& g, const float* gy, const float* w, float* gx,
                           const InputDropout* dropout) {
  count(g);
  const ConvAlgo algo = algo_for(g, dropout);
  dispatch(ConvPass::input_grad, g, algo, [&] {
    switch (algo) {
      case ConvAlgo::Fft: return fft::conv2d_backward_input(g, gy, w, gx);
      case ConvAlgo::Direct: return direct::conv2d_backward_input(g, gy, w, gx, dropout);
      default: return gemm::conv2d_backward_input(g, gy, w, gx);
    }
  });
}

void conv2d_backward_weight(const ConvGeom& g, const float* x, const float* gy, float* gw, float* gbias,
                            const InputDropout* dropout) {
  count(g);
  ConvAlgo algo = algo_for(g, dropout);
  if (algo == ConvAlgo::Direct && !direct::supports_weight_grad(g)) algo = ConvAlgo::Gemm;
  dispatch(ConvPass::weight_grad, g, algo, [&] {
    switch (algo) {
      case ConvAlgo::Fft: return fft::conv2d_backward_weight(g, x, gy, gw, gbias);
      case ConvAlgo::Direct: return direct::conv2d_backward_weight(g, x, gy, gw, gbias, dropout);
      default: return gemm::conv2d_backward_weight(g, x, gy, gw, gbias);
    }
  });
}

void conv2d_forward_and_backward_weight(const ConvGeom& g, const float* x, const float* w, float* y, const float* gy,
                                        float* gw, float* gbias) {
  if (choose_conv_algo(g) != ConvAlgo::Fft) {
    conv2d_forward(g, x, w, nullptr, y);
    conv2d_backward_weight(g, x, gy, gw, gbias);
    return;
  }
  count(g);  // the FLOPs of both passes, as the two kernels would count them
  count(g);
  if (!conv_profiling()) return fft::conv2d_forward_and_backward_weight(g, x, w, y, gy, gw, gbias);
  double seconds_forward = 0, seconds_weight = 0;
  fft::conv2d_forward_and_backward_weight(g, x, w, y, gy, gw, gbias, {}, &seconds_forward, &seconds_weight);
  note_pass(ConvPass::forward, g, ConvAlgo::Fft, seconds_forward);  // as the two kernels would have noted
  note_pass(ConvPass::weight_grad, g, ConvAlgo::Fft, seconds_weight, /*shared_input=*/true);
}

}  // namespace grasp::kernels
