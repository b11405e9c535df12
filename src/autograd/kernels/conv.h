// Raw float32 convolution kernels shared by conv2d and conv_transpose2d (NCHW, PyTorch layouts).
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace grasp::kernels {

// Geometry of a plain 2-D convolution: input [N, C_in, H, W], weight [C_out, C_in, kH, kW],
// output [N, C_out, H_out, W_out] with H_out = (H + 2*pad_h - kH) / stride_h + 1 (floor).
// A transposed convolution with weight [Ci, Co, k, k], stride s, padding p and output padding op
// is expressed with the *conv* geometry whose input is the transposed conv's output
// (C_in = Co, H = (h-1)*s - 2p + k + op) and whose output is the transposed conv's input
// (C_out = Ci, H_out = h); the same weight memory then has the conv layout [C_out, C_in, k, k].
struct ConvGeom {
  int N = 1, C_in = 1, H = 1, W = 1;
  int C_out = 1, kH = 1, kW = 1;
  int stride_h = 1, stride_w = 1, pad_h = 0, pad_w = 0;
  int H_out() const { return (H + 2 * pad_h - kH) / stride_h + 1; }
  int W_out() const { return (W + 2 * pad_w - kW) / stride_w + 1; }
  // Multiply-accumulate count of one forward pass (direct convolution), times 2 for FLOPs.
  double flops() const { return 2.0 * N * C_out * H_out() * W_out() * C_in * kH * kW; }
};

// Dropout on the input, folded into a direct convolution: output channel oc reads x[i] * scale where
// bit i of planes[oc / (C_out / count)] is set and 0 where it is clear (i the flat index into x
// [N, C_in, H, W]; bit i is bit i % 8 of byte i / 8). Each plane holds dropout_plane_bytes(numel of x)
// bytes. count divides C_out: output channel groups that each see their own dropout of x (several
// heads on one feature map) read x once instead of each a dropped-out copy.
struct InputDropout {
  const uint8_t* const* planes = nullptr;
  int count = 0;
  float scale = 1.f;
};
size_t dropout_plane_bytes(int64_t numel);  // ceil(numel / 8) plus the slack the kernels read past it
// True when the three kernels below can take an InputDropout for g (the direct path, chosen by Auto or forced).
bool supports_input_dropout(const ConvGeom& g);

// y[N, C_out, H_out, W_out] = conv(x, w) + bias (bias [C_out] may be null). Overwrites y.
// With `dropout` (supports_input_dropout(g)), x is seen through it: conv(dropout(x), w) + bias.
void conv2d_forward(const ConvGeom& g, const float* x, const float* w, const float* bias, float* y,
                    const InputDropout* dropout = nullptr);

// gx[N, C_in, H, W] = d(sum gy * conv(x, w)) / dx. Overwrites gx. (This is also the forward pass
// of the transposed convolution.) With `dropout`: the gradient with respect to x of the forward
// with that dropout (each channel group's part masked and scaled by its own plane).
void conv2d_backward_input(const ConvGeom& g, const float* gy, const float* w, float* gx,
                           const InputDropout* dropout = nullptr);

// gw[C_out, C_in, kH, kW] = d/dw and, if gbias is not null, gbias[C_out] = sum of gy over N, H, W.
// Overwrites both. With `dropout`: of the forward with that dropout.
void conv2d_backward_weight(const ConvGeom& g, const float* x, const float* gy, float* gw, float* gbias,
                            const InputDropout* dropout = nullptr);

// conv2d_forward(g, x, w, nullptr, y) and conv2d_backward_weight(g, x, gy, gw, gbias) together: a
// transposed convolution's backward (its input and weight gradients), whose two passes read the
// same x. On the FFT path x's tiles are transformed once for both; otherwise the two kernels run.
void conv2d_forward_and_backward_weight(const ConvGeom& g, const float* x, const float* w, float* y, const float* gy,
                                        float* gw, float* gbias);

// Algorithm behind the three kernels above. Auto picks per geometry (choose_conv_algo); the
// explicit namespaces below run one algorithm regardless (tests and benchmarks use them).
enum class ConvAlgo { Auto, Gemm, Fft, Direct };

// What Auto runs for g: Fft for stride-1 convolutions with kernels >= 3 (cost model; under
// ConvPrecision::bf16 FFT must win by a wider margin over the faster bf16 GEMM), Direct for
// stride-1 non-1x1 convolutions with at most 4 output channels, else Gemm. A forced algorithm that cannot run g
// falls back to Gemm.
ConvAlgo choose_conv_algo(const ConvGeom& g);
// Forces the algorithm used by the three kernels above (Auto restores the cost model). Global,
// meant for benchmarks and experiments; not thread-safe against concurrent kernel calls.
void set_conv_algo(ConvAlgo algo);
// Arithmetic of the convolutions. fp32: float32 throughout (the default). bf16: the im2col GEMMs
// of all three passes (conv and transposed conv share them) round their operands to bfloat16 and
// multiply with float32 accumulation (bgemm.h); the FFT path does the same to its per-bin channel
// products (spectra of the tiles and kernels rounded, transforms in float32: by Parseval the
// rounding error's energy is that of rounding the operands themselves); direct layers stay
// float32. Inputs, outputs, weights and gradients stay float32 in memory.
enum class ConvPrecision { fp32, bf16 };
// Process-wide, like set_conv_algo. bf16 on a CPU without AVX512_BF16 (cpu_has_bf16) throws
// grasp::Error with one line naming the instruction set; fp32 always succeeds.
void set_conv_precision(ConvPrecision precision);
// The precision of the calling thread's convolutions: its ThreadConvPrecision if one is alive, else the
// process-wide one. The kernels read it before their OpenMP regions, so their worker threads follow it.
ConvPrecision conv_precision();
// "fp32" or "bf16"; conv_precision_from_name throws grasp::Error naming `what` for anything else.
const char* conv_precision_name(ConvPrecision precision);
ConvPrecision conv_precision_from_name(const std::string& name, const std::string& what);
// Sets the process-wide precision for a scope and restores the previous one.
class ScopedConvPrecision {
 public:
  explicit ScopedConvPrecision(ConvPrecision precision);
  ~ScopedConvPrecision();
  ScopedConvPrecision(const ScopedConvPrecision&) = delete;
  ScopedConvPrecision& operator=(const ScopedConvPrecision&) = delete;

 private:
  ConvPrecision previous_;
};
// This thread's convolutions at `precision` for a scope, whatever the process-wide precision other
// threads keep using (a model with its own precision in a multi-threaded host, e.g. Python); the
// thread's previous setting is restored. bf16 without AVX512_BF16 throws as set_conv_precision does.
class ThreadConvPrecision {
 public:
  explicit ThreadConvPrecision(ConvPrecision precision);
  ~ThreadConvPrecision();
  ThreadConvPrecision(const ThreadConvPrecision&) = delete;
  ThreadConvPrecision& operator=(const ThreadConvPrecision&) = delete;

 private:
  int previous_;  // the thread's override before, -1 for none
};
// Direct-convolution FLOPs (ConvGeom::flops) of every call of the three kernels above since the
// process started, whatever algorithm ran them: benchmarks read it before and after a step, so a
// faster algorithm shows as a higher FLOP rate.
double conv_flops_dispatched();
// True when the FFT path can run g (stride 1 in both directions).
bool fft_supports(const ConvGeom& g);

// Optional record of every call of the three kernels above (`grasp bench --layers`), off by
// default: which pass, the algorithm that ran, the geometry, the time, the FLOPs that algorithm
// executes, and the layer (the ConvProfileTag of the calling thread: conv2d tags its weight; a
// transposed convolution runs its forward as input_grad and its input gradient as forward).
enum class ConvPass { forward, input_grad, weight_grad };
struct ConvCall {
  ConvPass pass = ConvPass::forward;
  ConvAlgo algo = ConvAlgo::Gemm;
  ConvGeom geom;
  double seconds = 0, flops = 0;
  const void* tag = nullptr;
  bool transposed = false;  // the tag is a transposed convolution's
  bool bf16 = false;        // ran its GEMMs or FFT channel products in bfloat16 (ConvPrecision::bf16)
  bool shared_input = false;  // a weight gradient that reused x's transforms of the forward it ran with
};
void start_conv_profile();               // clears the record and starts it
std::vector<ConvCall> stop_conv_profile();  // stops it; the calls in order
bool conv_profiling();
void note_conv_call(const ConvCall& call);
// The tag of the calling thread (null outside every ConvProfileTag).
const void* conv_profile_tag();
class ConvProfileTag {
 public:
  explicit ConvProfileTag(const void* layer, bool transposed = false);
  ~ConvProfileTag();
  ConvProfileTag(const ConvProfileTag&) = delete;
  ConvProfileTag& operator=(const ConvProfileTag&) = delete;

 private:
  const void* previous_;
  bool previous_transposed_;
};
// FLOPs `algo` executes for one call on g: GEMM and direct the direct count (im2col keeps the
// padding zeros); FFT its real transforms (2.5 n log2 n each) and per-bin channel products.
double executed_flops(ConvAlgo algo, const ConvGeom& g, bool shared_input = false);  // shared_input: x's transforms not run

// im2col / col2im + SGEMM (sgemm.h; bgemm.h under ConvPrecision::bf16), parallel over (image, output-row tile) with OpenMP.
namespace gemm {
void conv2d_forward(const ConvGeom& g, const float* x, const float* w, const float* bias, float* y);
void conv2d_backward_input(const ConvGeom& g, const float* gy, const float* w, float* gx);
void conv2d_backward_weight(const ConvGeom& g, const float* x, const float* gy, float* gw, float* gbias);
}  // namespace gemm

// Direct stride-1 convolution for at most kMaxOutChannels output channels (register-blocked over
// 4 channels x 64 columns; the input gradient runs as a correlation with the rotated kernels).
// The weight gradient keeps all C_out x kH x kW sums in registers: 1x1 up to 8 channels, 2x2 up
// to 4, 3x3 for 1 (supports_weight_grad); other shapes use gemm::conv2d_backward_weight.
namespace direct {
constexpr int kMaxOutChannels = 8;
bool supports(const ConvGeom& g);
bool supports_weight_grad(const ConvGeom& g);
void conv2d_forward(const ConvGeom& g, const float* x, const float* w, const float* bias, float* y,
                    const InputDropout* dropout = nullptr);
void conv2d_backward_input(const ConvGeom& g, const float* gy, const float* w, float* gx,
                           const InputDropout* dropout = nullptr);
void conv2d_backward_weight(const ConvGeom& g, const float* x, const float* gy, float* gw, float* gbias,
                            const InputDropout* dropout = nullptr);
}  // namespace direct

// Overlap-save FFT convolution, stride 1 only. The input is cut into tiles of tile_h x tile_w
// samples (the transform size, powers of two) overlapping by k - 1; 2-D FFTs run 32 tiles at a
// time (one per SIMD lane) and the channel sums run per frequency bin. A cost model picks the
// tile size unless the options fix it (tests use that).
namespace fft {
struct Options {
  int tile_h = 0, tile_w = 0;  // transform size; 0 = chosen by the cost model
  int chunk_vectors = 0;       // groups of 16 tiles transformed per pass; 0 = by memory budget
};
// Transform size the cost model picks for g (as {tile_h, tile_w}).
Options choose_tile(const ConvGeom& g);
// Estimated single-thread time (ns) of one pass with that tile, and of the GEMM path.
double estimated_ns(const ConvGeom& g, const Options& tile);
double estimated_gemm_ns(const ConvGeom& g);
void conv2d_forward(const ConvGeom& g, const float* x, const float* w, const float* bias, float* y,
                    const Options& opt = {});
void conv2d_backward_input(const ConvGeom& g, const float* gy, const float* w, float* gx, const Options& opt = {});
void conv2d_backward_weight(const ConvGeom& g, const float* x, const float* gy, float* gw, float* gbias,
                            const Options& opt = {});
// conv2d_forward (no bias) and conv2d_backward_weight in one pass over x's tiles, transformed once
// for both; the seconds of each part (x's transforms counted with the forward) are added to
// *seconds_forward / *seconds_weight when given.
void conv2d_forward_and_backward_weight(const ConvGeom& g, const float* x, const float* w, float* y, const float* gy,
                                        float* gw, float* gbias, const Options& opt = {},
                                        double* seconds_forward = nullptr, double* seconds_weight = nullptr);
}  // namespace fft

// Slow, obviously-correct loops used as the test oracle for the three kernels above.
namespace reference {
void conv2d_forward(const ConvGeom& g, const float* x, const float* w, const float* bias, float* y);
void conv2d_backward_input(const ConvGeom& g, const float* gy, const float* w, float* gx);
void conv2d_backward_weight(const ConvGeom& g, const float* x, const float* gy, float* gw, float* gbias);
}  // namespace reference

}  // namespace grasp::kernels
