// Conv kernels (GEMM, FFT and the Auto dispatch) against the reference loops, on random and GI-NNet geometries.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "autograd/kernels/conv.h"
#include "common/check.h"

namespace grasp::kernels {
namespace {

std::string describe(const ConvGeom& g) {
  std::ostringstream os;
  os << "N" << g.N << " Cin" << g.C_in << " " << g.H << "x" << g.W << " Cout" << g.C_out << " k" << g.kH << "x"
     << g.kW << " s" << g.stride_h << "x" << g.stride_w << " p" << g.pad_h << "x" << g.pad_w << " -> " << g.H_out()
     << "x" << g.W_out();
  return os.str();
}

std::vector<float> random_values(size_t n, std::mt19937& rng) {
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<float> v(n);
  for (auto& e : v) e = u(rng);
  return v;
}

// max |a - b| / max |b|: the error relative to the output's scale.
double relative_error(const std::vector<float>& a, const std::vector<float>& b) {
  double diff = 0.0, scale = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    if (!std::isfinite(a[i])) return std::numeric_limits<double>::infinity();
    diff = std::max(diff, std::abs(double(a[i]) - b[i]));
    scale = std::max(scale, std::abs(double(b[i])));
  }
  return scale > 0.0 ? diff / scale : diff;
}

// The three kernels of one algorithm (FFT with fixed options).
struct Kernels {
  std::function<void(const ConvGeom&, const float*, const float*, const float*, float*)> forward;
  std::function<void(const ConvGeom&, const float*, const float*, float*)> backward_input;
  std::function<void(const ConvGeom&, const float*, const float*, float*, float*)> backward_weight;
};

Kernels kernels_for(ConvAlgo algo, const fft::Options& opt = {}) {
  switch (algo) {
    case ConvAlgo::Gemm:
      return {&gemm::conv2d_forward, &gemm::conv2d_backward_input, &gemm::conv2d_backward_weight};
    case ConvAlgo::Fft:
      return {[opt](const ConvGeom& g, const float* x, const float* w, const float* b, float* y) {
                fft::conv2d_forward(g, x, w, b, y, opt);
              },
              [opt](const ConvGeom& g, const float* gy, const float* w, float* gx) {
                fft::conv2d_backward_input(g, gy, w, gx, opt);
              },
              [opt](const ConvGeom& g, const float* x, const float* gy, float* gw, float* gb) {
                fft::conv2d_backward_weight(g, x, gy, gw, gb, opt);
              }};
    case ConvAlgo::Direct:
      return {[](const ConvGeom& g, const float* x, const float* w, const float* b, float* y) {
                direct::conv2d_forward(g, x, w, b, y);
              },
              [](const ConvGeom& g, const float* gy, const float* w, float* gx) {
                direct::conv2d_backward_input(g, gy, w, gx);
              },
              [](const ConvGeom& g, const float* x, const float* gy, float* gw, float* gb) {
                // Shapes without a register-resident weight gradient go through the dispatcher.
                if (direct::supports_weight_grad(g)) direct::conv2d_backward_weight(g, x, gy, gw, gb);
                else conv2d_backward_weight(g, x, gy, gw, gb);
              }};
    default:
      return {[](const ConvGeom& g, const float* x, const float* w, const float* b, float* y) {
                conv2d_forward(g, x, w, b, y);
              },
              [](const ConvGeom& g, const float* gy, const float* w, float* gx) { conv2d_backward_input(g, gy, w, gx); },
              [](const ConvGeom& g, const float* x, const float* gy, float* gw, float* gb) {
                conv2d_backward_weight(g, x, gy, gw, gb);
              }};
  }
}

// Runs all three kernels of algo on random data and compares each with the reference.
void expect_matches_reference(const ConvGeom& g, ConvAlgo algo, double tol, unsigned seed,
                              const fft::Options& opt = {}) {
  SCOPED_TRACE(describe(g) + " tile " + std::to_string(opt.tile_h) + "x" + std::to_string(opt.tile_w) +
               " chunk " + std::to_string(opt.chunk_vectors));
  ASSERT_GE(g.H_out(), 1);
  ASSERT_GE(g.W_out(), 1);
  std::mt19937 rng(seed);
  const size_t nx = size_t(g.N) * g.C_in * g.H * g.W;
  const size_t ny = size_t(g.N) * g.C_out * g.H_out() * g.W_out();
  const size_t nw = size_t(g.C_out) * g.C_in * g.kH * g.kW;
  const auto x = random_values(nx, rng), w = random_values(nw, rng), gy = random_values(ny, rng);
  const auto bias = random_values(g.C_out, rng);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const Kernels k = kernels_for(algo, opt);

  std::vector<float> y(ny, nan), y_ref(ny);
  k.forward(g, x.data(), w.data(), bias.data(), y.data());
  reference::conv2d_forward(g, x.data(), w.data(), bias.data(), y_ref.data());
  EXPECT_LE(relative_error(y, y_ref), tol) << "forward";

  std::vector<float> y_nb(ny, nan), y_nb_ref(ny);
  k.forward(g, x.data(), w.data(), nullptr, y_nb.data());
  reference::conv2d_forward(g, x.data(), w.data(), nullptr, y_nb_ref.data());
  EXPECT_LE(relative_error(y_nb, y_nb_ref), tol) << "forward without bias";

  std::vector<float> gx(nx, nan), gx_ref(nx);
  k.backward_input(g, gy.data(), w.data(), gx.data());
  reference::conv2d_backward_input(g, gy.data(), w.data(), gx_ref.data());
  EXPECT_LE(relative_error(gx, gx_ref), tol) << "backward_input";

  std::vector<float> gw(nw, nan), gw_ref(nw), gb(g.C_out, nan), gb_ref(g.C_out);
  k.backward_weight(g, x.data(), gy.data(), gw.data(), gb.data());
  reference::conv2d_backward_weight(g, x.data(), gy.data(), gw_ref.data(), gb_ref.data());
  EXPECT_LE(relative_error(gw, gw_ref), tol) << "backward_weight";
  EXPECT_LE(relative_error(gb, gb_ref), tol) << "backward_weight bias";

  std::vector<float> gw_nb(nw, nan);
  k.backward_weight(g, x.data(), gy.data(), gw_nb.data(), nullptr);
  EXPECT_LE(relative_error(gw_nb, gw_ref), tol) << "backward_weight without bias";
}

// Random small geometries: stride 1/2, padding 0..4, kernels 1..9 (non-square), channels 1..7, batch 1..3.
std::vector<ConvGeom> random_geometries(int count, bool stride_one, unsigned seed) {
  std::mt19937 rng(seed);
  auto pick = [&](int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); };
  std::vector<ConvGeom> out;
  while (int(out.size()) < count) {
    ConvGeom g;
    g.N = pick(1, 3);
    g.C_in = pick(1, 7);
    g.C_out = pick(1, 7);
    g.kH = pick(1, 9);
    g.kW = pick(1, 9);
    g.stride_h = stride_one ? 1 : pick(1, 2);
    g.stride_w = stride_one ? 1 : pick(1, 2);
    g.pad_h = pick(0, 4);
    g.pad_w = pick(0, 4);
    g.H = pick(std::max(1, g.kH - 2 * g.pad_h), g.kH + 14);
    g.W = pick(std::max(1, g.kW - 2 * g.pad_w), g.kW + 14);
    out.push_back(g);
  }
  return out;
}

ConvGeom geom(int N, int C_in, int H, int W, int C_out, int k, int stride, int pad) {
  ConvGeom g;
  g.N = N, g.C_in = C_in, g.H = H, g.W = W, g.C_out = C_out, g.kH = g.kW = k;
  g.stride_h = g.stride_w = stride, g.pad_h = g.pad_w = pad;
  return g;
}

// The conv geometry of a transposed conv Ci -> Co (kernel k, stride s, pad p, output pad op) on an h x h input.
ConvGeom transposed_geom(int N, int Ci, int Co, int h, int k, int s, int p, int op) {
  return geom(N, Co, (h - 1) * s - 2 * p + k + op, (h - 1) * s - 2 * p + k + op, Ci, k, s, p);
}

constexpr double kTol = 1e-5;

TEST(ConvKernels, GemmMatchesReferenceOnRandomGeometries) {
  unsigned seed = 1;
  for (const ConvGeom& g : random_geometries(150, false, 42)) expect_matches_reference(g, ConvAlgo::Gemm, kTol, seed++);
}

TEST(ConvKernels, AutoMatchesReferenceOnRandomGeometries) {
  unsigned seed = 1000;
  for (const ConvGeom& g : random_geometries(60, false, 7)) expect_matches_reference(g, ConvAlgo::Auto, kTol, seed++);
}

TEST(ConvKernels, GemmHandlesLargeColumnTilesAndPointwise) {
  // K * W_out beyond the column budget (one output row per tile) and the 1x1 direct path.
  expect_matches_reference(geom(1, 30, 20, 240, 3, 9, 1, 4), ConvAlgo::Gemm, kTol, 5);
  expect_matches_reference(geom(2, 9, 17, 23, 5, 1, 1, 0), ConvAlgo::Gemm, kTol, 6);
  expect_matches_reference(geom(3, 4, 12, 9, 6, 1, 2, 0), ConvAlgo::Gemm, kTol, 7);
  expect_matches_reference(geom(1, 3, 10, 10, 2, 1, 1, 1), ConvAlgo::Gemm, kTol, 8);
  // Output channels past 16: the weight gradient's transposes run 16 x 16 register blocks, with
  // ragged rows (37) and columns (tiles of 29 and 8 pixels a row) left over, or none (32 x 64).
  expect_matches_reference(geom(2, 5, 13, 29, 37, 3, 1, 1), ConvAlgo::Gemm, kTol, 9);
  expect_matches_reference(geom(1, 4, 16, 16, 32, 4, 2, 1), ConvAlgo::Gemm, kTol, 10);
}

// GI-NNet layer geometries at full spatial size, reduced channel counts.
std::vector<ConvGeom> ginnet_reduced_geometries() {
  return {
      geom(1, 4, 224, 224, 3, 9, 1, 4),            // conv1 4->32 k9 p4
      geom(2, 3, 224, 224, 2, 4, 2, 1),            // conv2 k4 s2 p1, 224 -> 112
      geom(1, 3, 56, 56, 4, 5, 1, 2),              // inception 5x5
      transposed_geom(1, 4, 3, 56, 4, 2, 1, 1),    // conv4 ConvT k4 s2 p1 op1, 56 -> 113
      transposed_geom(2, 3, 2, 113, 4, 2, 2, 1),   // conv5 ConvT k4 s2 p2 op1, 113 -> 225
      transposed_geom(1, 2, 2, 225, 9, 1, 4, 0),   // conv6 ConvT k9 s1 p4, 225 -> 225
  };
}

TEST(ConvKernels, GemmMatchesReferenceOnGinnetGeometries) {
  unsigned seed = 77;
  for (const ConvGeom& g : ginnet_reduced_geometries()) expect_matches_reference(g, ConvAlgo::Gemm, kTol, seed++);
}

TEST(ConvKernels, TransposedGeometryHasGinnetSizes) {
  EXPECT_EQ(transposed_geom(1, 128, 64, 56, 4, 2, 1, 1).H, 113);
  EXPECT_EQ(transposed_geom(1, 128, 64, 56, 4, 2, 1, 1).H_out(), 56);
  EXPECT_EQ(transposed_geom(1, 64, 32, 113, 4, 2, 2, 1).H, 225);
  EXPECT_EQ(transposed_geom(1, 64, 32, 113, 4, 2, 2, 1).H_out(), 113);
  EXPECT_EQ(transposed_geom(1, 32, 32, 225, 9, 1, 4, 0).H_out(), 225);
}


// Single precision FFT: errors stay around 1e-6 of the output scale at these sizes.
constexpr double kFftTol = 1e-5;

TEST(ConvKernelsFft, MatchesReferenceOnRandomGeometriesWithChosenTiles) {
  unsigned seed = 500;
  for (const ConvGeom& g : random_geometries(60, true, 11)) expect_matches_reference(g, ConvAlgo::Fft, kFftTol, seed++);
}

int next_pow2(int n) {
  int p = 2;
  while (p < n) p *= 2;
  return p;
}

TEST(ConvKernelsFft, MatchesReferenceWithManySmallTilesAndChunks) {
  // Forced small transforms (the smallest power of two >= k, or twice that): many overlapping
  // tiles, partial edge tiles, one or two lane vectors of tiles per chunk.
  std::mt19937 rng(3);
  unsigned seed = 600;
  for (const ConvGeom& g : random_geometries(60, true, 13)) {
    fft::Options opt;
    opt.tile_h = next_pow2(g.kH) << std::uniform_int_distribution<int>(0, 1)(rng);
    opt.tile_w = next_pow2(g.kW) << std::uniform_int_distribution<int>(0, 1)(rng);
    opt.chunk_vectors = std::uniform_int_distribution<int>(1, 2)(rng);
    expect_matches_reference(g, ConvAlgo::Fft, kFftTol, seed++, opt);
  }
}

TEST(ConvKernelsFft, MatchesReferenceOnGinnet9x9Geometries) {
  // conv1 (4 -> 32, k9 p4 at 224) and conv6 (ConvT 32 -> 32, k9 p4 at 225) with reduced channels,
  // with the tile the cost model picks for the full-size layer.
  ConvGeom conv1 = geom(2, 4, 224, 224, 3, 9, 1, 4), conv6 = transposed_geom(1, 3, 2, 225, 9, 1, 4, 0);
  ConvGeom conv1_full = conv1, conv6_full = conv6;
  conv1_full.N = 8, conv1_full.C_out = 32, conv6_full.N = 8, conv6_full.C_in = conv6_full.C_out = 32;
  fft::Options t1 = fft::choose_tile(conv1_full), t6 = fft::choose_tile(conv6_full);
  t1.chunk_vectors = 3;
  expect_matches_reference(conv1, ConvAlgo::Fft, kFftTol, 90, t1);
  expect_matches_reference(conv6, ConvAlgo::Fft, kFftTol, 91, t6);
  expect_matches_reference(conv6, ConvAlgo::Fft, kFftTol, 92);
}

// A transposed convolution's backward in one pass: the correlation y = x * w and the weight gradient
// against gy from the same transforms of x, each matching the reference; with the tile and chunk
// options (many chunks: the weight gradient accumulates across them) and through the dispatcher
// (FFT for a 9x9, the two separate kernels for a 3x3 on GEMM).
TEST(ConvKernelsFft, ForwardAndWeightGradientInOnePassMatchReference) {
  struct Case {
    ConvGeom g;
    fft::Options opt;
  };
  const std::vector<Case> cases = {{transposed_geom(2, 3, 4, 40, 9, 1, 4, 0), {}},
                                   {geom(3, 5, 29, 23, 6, 5, 1, 2), {16, 16, 1}},
                                   {geom(1, 2, 30, 31, 3, 9, 1, 3), {16, 32, 2}}};
  ASSERT_EQ(choose_conv_algo(cases[0].g), ConvAlgo::Fft) << "the dispatched call below runs the one-pass FFT";
  unsigned seed = 700;
  for (const auto& [g, opt] : cases) {
    SCOPED_TRACE(describe(g));
    std::mt19937 rng(seed++);
    const size_t nx = size_t(g.N) * g.C_in * g.H * g.W, ny = size_t(g.N) * g.C_out * g.H_out() * g.W_out();
    const size_t nw = size_t(g.C_out) * g.C_in * g.kH * g.kW;
    const auto x = random_values(nx, rng), w = random_values(nw, rng), gy = random_values(ny, rng);
    std::vector<float> y(ny), gw(nw), gb(g.C_out), ry(ny), rgw(nw), rgb(g.C_out);
    fft::conv2d_forward_and_backward_weight(g, x.data(), w.data(), y.data(), gy.data(), gw.data(), gb.data(), opt);
    reference::conv2d_forward(g, x.data(), w.data(), nullptr, ry.data());
    reference::conv2d_backward_weight(g, x.data(), gy.data(), rgw.data(), rgb.data());
    EXPECT_LE(relative_error(y, ry), kFftTol) << "forward";
    EXPECT_LE(relative_error(gw, rgw), kFftTol) << "weight grad";
    EXPECT_LE(relative_error(gb, rgb), kFftTol) << "bias grad";
    std::vector<float> dy(ny), dgw(nw), dgb(g.C_out);
    conv2d_forward_and_backward_weight(g, x.data(), w.data(), dy.data(), gy.data(), dgw.data(), dgb.data());
    EXPECT_LE(relative_error(dy, ry), kFftTol) << "dispatched forward";
    EXPECT_LE(relative_error(dgw, rgw), kFftTol) << "dispatched weight grad";
  }
  // The per-part seconds (the layer table's two rows): both counted, together within the call's wall time.
  {
    const ConvGeom& g = cases[0].g;
    std::mt19937 rng(1);
    const auto x = random_values(size_t(g.N) * g.C_in * g.H * g.W, rng);
    const auto w = random_values(size_t(g.C_out) * g.C_in * g.kH * g.kW, rng);
    const auto gy = random_values(size_t(g.N) * g.C_out * g.H_out() * g.W_out(), rng);
    std::vector<float> y(gy.size()), gw(w.size());
    double forward_s = 0, weight_s = 0;
    const auto t0 = std::chrono::steady_clock::now();
    fft::conv2d_forward_and_backward_weight(g, x.data(), w.data(), y.data(), gy.data(), gw.data(), nullptr, {},
                                            &forward_s, &weight_s);
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_GT(forward_s, 0.0);
    EXPECT_GT(weight_s, 0.0);
    EXPECT_LE(forward_s + weight_s, wall_s);
  }
  const ConvGeom small = geom(2, 3, 9, 9, 4, 3, 1, 1);  // Auto: GEMM, the two kernels
  ASSERT_NE(choose_conv_algo(small), ConvAlgo::Fft);
  std::mt19937 rng(9);
  const auto x = random_values(size_t(2) * 3 * 81, rng), w = random_values(4 * 3 * 9, rng);
  const auto gy = random_values(size_t(2) * 4 * 81, rng);
  std::vector<float> y(2 * 4 * 81), gw(4 * 3 * 9), ry(y.size()), rgw(gw.size()), rgb(4);
  conv2d_forward_and_backward_weight(small, x.data(), w.data(), y.data(), gy.data(), gw.data(), nullptr);
  reference::conv2d_forward(small, x.data(), w.data(), nullptr, ry.data());
  reference::conv2d_backward_weight(small, x.data(), gy.data(), rgw.data(), rgb.data());
  EXPECT_LE(relative_error(y, ry), kTol);
  EXPECT_LE(relative_error(gw, rgw), kTol);
}

TEST(ConvKernelsFft, AutoUsesFftForStrideOneLayersWithKernelsOf3AndMore) {
  ConvGeom conv1 = geom(8, 4, 224, 224, 32, 9, 1, 4), conv6 = transposed_geom(8, 32, 32, 225, 9, 1, 4, 0);
  EXPECT_EQ(choose_conv_algo(conv1), ConvAlgo::Fft);
  EXPECT_EQ(choose_conv_algo(conv6), ConvAlgo::Fft);
  EXPECT_EQ(choose_conv_algo(geom(1, 4, 224, 224, 32, 9, 1, 4)), ConvAlgo::Fft);  // inference, batch 1
  EXPECT_EQ(choose_conv_algo(geom(8, 32, 56, 56, 68, 3, 1, 1)), ConvAlgo::Fft);   // inception 3x3
  EXPECT_EQ(choose_conv_algo(geom(8, 128, 56, 56, 128, 3, 1, 1)), ConvAlgo::Fft); // residual 3x3
  EXPECT_EQ(choose_conv_algo(geom(8, 128, 56, 56, 36, 1, 1, 0)), ConvAlgo::Gemm); // 1x1
  EXPECT_EQ(choose_conv_algo(geom(8, 32, 224, 224, 64, 4, 2, 1)), ConvAlgo::Gemm);
  set_conv_algo(ConvAlgo::Gemm);
  EXPECT_EQ(choose_conv_algo(conv6), ConvAlgo::Gemm);
  set_conv_algo(ConvAlgo::Fft);
  EXPECT_EQ(choose_conv_algo(geom(8, 32, 56, 56, 68, 3, 1, 1)), ConvAlgo::Fft);
  EXPECT_EQ(choose_conv_algo(geom(8, 32, 224, 224, 64, 4, 2, 1)), ConvAlgo::Gemm);  // stride 2: no FFT
  set_conv_algo(ConvAlgo::Auto);
}

TEST(ConvKernelsFft, RejectsStridedGeometry) {
  const ConvGeom g = geom(1, 1, 8, 8, 1, 3, 2, 0);
  std::vector<float> x(64), w(9), y(size_t(g.H_out()) * g.W_out());
  EXPECT_THROW(fft::conv2d_forward(g, x.data(), w.data(), nullptr, y.data()), grasp::Error);
}


TEST(ConvKernelsDirect, MatchesReferenceOnRandomGeometries) {
  // Stride 1, output channels 1..7, kernels 1..9 (the weight gradient of most shapes falls back).
  unsigned seed = 800;
  for (const ConvGeom& g : random_geometries(80, true, 17)) expect_matches_reference(g, ConvAlgo::Direct, kTol, seed++);
}

TEST(ConvKernelsDirect, MatchesReferenceOnRegisterResidentWeightGradShapes) {
  unsigned seed = 900;
  for (int co = 1; co <= 8; ++co) {
    expect_matches_reference(geom(2, 9, 13, 37, co, 1, 1, 0), ConvAlgo::Direct, kTol, seed++);
    if (co <= 4) expect_matches_reference(geom(2, 5, 11, 21, co, 2, 1, co % 2), ConvAlgo::Direct, kTol, seed++);
  }
  expect_matches_reference(geom(3, 4, 17, 19, 1, 3, 1, 1), ConvAlgo::Direct, kTol, seed++);
  // GI-NNet heads (32 -> 1, k2, 225 -> 224) and the inception 1x1 128 -> 8, reduced input channels.
  expect_matches_reference(geom(2, 6, 225, 225, 1, 2, 1, 0), ConvAlgo::Direct, kTol, seed++);
  expect_matches_reference(geom(2, 24, 56, 56, 8, 1, 1, 0), ConvAlgo::Direct, kTol, seed++);
}

// The direct kernels with an InputDropout against the reference on explicitly dropped-out copies:
// output channel group i of count sees x * scale where plane i's bit is set.
void expect_dropout_matches_reference(const ConvGeom& g, int count, unsigned seed) {
  SCOPED_TRACE(describe(g) + " planes " + std::to_string(count));
  std::mt19937 rng(seed);
  const size_t nx = size_t(g.N) * g.C_in * g.H * g.W, ny = size_t(g.N) * g.C_out * g.H_out() * g.W_out();
  const size_t nw = size_t(g.C_out) * g.C_in * g.kH * g.kW, per = g.C_out / count, hw = size_t(g.H_out()) * g.W_out();
  const auto x = random_values(nx, rng), w = random_values(nw, rng), gy = random_values(ny, rng);
  const auto bias = random_values(g.C_out, rng);
  const float scale = 1.f / 0.7f;
  std::vector<std::vector<uint8_t>> bytes(count, std::vector<uint8_t>(dropout_plane_bytes(int64_t(nx)), 0));
  std::vector<const uint8_t*> planes;
  std::vector<std::vector<float>> xd(count, std::vector<float>(nx));
  for (int p = 0; p < count; ++p) {
    for (size_t i = 0; i < nx; ++i) {
      const bool keep = std::uniform_real_distribution<float>(0.f, 1.f)(rng) < 0.7f;
      if (keep) bytes[p][i / 8] |= uint8_t(1u << (i % 8));
      xd[p][i] = keep ? x[i] * scale : 0.f;
    }
    planes.push_back(bytes[p].data());
  }
  const InputDropout d{planes.data(), count, scale};
  auto group_of = [&](size_t channel) { return int(channel / per); };

  std::vector<float> y(ny), y_ref(ny), t(ny);
  direct::conv2d_forward(g, x.data(), w.data(), bias.data(), y.data(), &d);
  for (int p = 0; p < count; ++p) {
    reference::conv2d_forward(g, xd[p].data(), w.data(), bias.data(), t.data());
    for (size_t i = 0; i < ny; ++i)
      if (group_of(i / hw % g.C_out) == p) y_ref[i] = t[i];
  }
  EXPECT_LE(relative_error(y, y_ref), kTol) << "forward";

  // d/dx: each group's part of the input gradient, through its own mask.
  std::vector<float> gx(nx), gx_ref(nx, 0.f), gyp(ny), tx(nx);
  direct::conv2d_backward_input(g, gy.data(), w.data(), gx.data(), &d);
  for (int p = 0; p < count; ++p) {
    for (size_t i = 0; i < ny; ++i) gyp[i] = group_of(i / hw % g.C_out) == p ? gy[i] : 0.f;
    reference::conv2d_backward_input(g, gyp.data(), w.data(), tx.data());
    for (size_t i = 0; i < nx; ++i) gx_ref[i] += (bytes[p][i / 8] >> (i % 8) & 1) ? tx[i] * scale : 0.f;
  }
  EXPECT_LE(relative_error(gx, gx_ref), kTol) << "backward_input";

  std::vector<float> gw(nw), gw_ref(nw), tw(nw), gb(g.C_out), gb_ref(g.C_out), tb(g.C_out);
  direct::conv2d_backward_weight(g, x.data(), gy.data(), gw.data(), gb.data(), &d);
  const size_t per_channel = nw / g.C_out;
  for (int p = 0; p < count; ++p) {
    reference::conv2d_backward_weight(g, xd[p].data(), gy.data(), tw.data(), tb.data());
    for (size_t i = 0; i < nw; ++i)
      if (group_of(i / per_channel) == p) gw_ref[i] = tw[i];
    gb_ref = tb;  // the bias gradient does not see the dropout
  }
  EXPECT_LE(relative_error(gw, gw_ref), kTol) << "backward_weight";
  EXPECT_LE(relative_error(gb, gb_ref), kTol) << "backward_weight bias";
}

TEST(ConvKernelsDirect, InputDropoutMatchesReferenceOnDroppedOutCopies) {
  unsigned seed = 1000;
  // Register-resident weight-gradient shapes, one plane and one per output channel; padding makes
  // windows start before a row (and before the first element), odd widths leave ragged bytes.
  for (int co = 1; co <= 4; ++co)
    for (int count : {1, co}) {
      expect_dropout_matches_reference(geom(2, 5, 11, 21, co, 2, 1, co % 2), count, seed++);
      expect_dropout_matches_reference(geom(1, 3, 9, 37, co, 1, 1, 0), count, seed++);
    }
  expect_dropout_matches_reference(geom(2, 6, 13, 70, 8, 1, 1, 0), 4, seed++);   // two channels per plane
  expect_dropout_matches_reference(geom(3, 4, 17, 19, 1, 3, 1, 1), 1, seed++);   // 3x3, padding 1
  expect_dropout_matches_reference(geom(2, 6, 225, 225, 4, 2, 1, 0), 4, seed++);  // GI-NNet's four heads
}

TEST(ConvKernelsDirect, InputDropoutOutsideTheDirectPathIsRefused) {
  std::vector<uint8_t> bytes(dropout_plane_bytes(2 * 4 * 16 * 16), 0xff);
  const uint8_t* planes[] = {bytes.data()};
  const InputDropout d{planes, 1, 1.f};
  const ConvGeom strided = geom(2, 4, 16, 16, 2, 2, 2, 0), wide = geom(2, 4, 16, 16, 16, 2, 1, 0);
  std::vector<float> x(2 * 4 * 16 * 16), w(16 * 4 * 4), y(2 * 16 * 16 * 16);
  EXPECT_FALSE(supports_input_dropout(strided));
  EXPECT_FALSE(supports_input_dropout(wide));
  EXPECT_THROW(conv2d_forward(strided, x.data(), w.data(), nullptr, y.data(), &d), grasp::Error);
  EXPECT_THROW(conv2d_forward(wide, x.data(), w.data(), nullptr, y.data(), &d), grasp::Error);
  EXPECT_TRUE(supports_input_dropout(geom(8, 32, 225, 225, 4, 2, 1, 0)));
  const InputDropout three{planes, 3, 1.f};  // 3 planes do not divide 4 output channels
  const ConvGeom heads = geom(1, 4, 16, 16, 4, 2, 1, 0);
  EXPECT_THROW(direct::conv2d_forward(heads, x.data(), w.data(), nullptr, y.data(), &three), grasp::Error);
}

TEST(ConvKernelsDirect, AutoPicksDirectForFewOutputChannels) {
  EXPECT_EQ(choose_conv_algo(geom(8, 32, 225, 225, 1, 2, 1, 0)), ConvAlgo::Direct);
  EXPECT_EQ(choose_conv_algo(geom(8, 32, 225, 225, 4, 2, 1, 0)), ConvAlgo::Direct);  // the four heads fused
  EXPECT_EQ(choose_conv_algo(geom(8, 128, 56, 56, 8, 1, 1, 0)), ConvAlgo::Gemm);
  EXPECT_EQ(choose_conv_algo(geom(8, 128, 56, 56, 36, 1, 1, 0)), ConvAlgo::Gemm);
  EXPECT_EQ(choose_conv_algo(geom(8, 16, 56, 56, 8, 3, 2, 1)), ConvAlgo::Gemm);  // strided
}

}  // namespace
}  // namespace grasp::kernels
