// The three conv passes under ConvPrecision::bf16 against the reference loops, the precision switch and its errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "autograd/kernels/bgemm.h"
#include "autograd/kernels/conv.h"
#include "common/check.h"

namespace grasp::kernels {
namespace {

#define SKIP_WITHOUT_BF16() \
  if (!cpu_has_bf16()) GTEST_SKIP() << "this CPU has no AVX512_BF16 (vdpbf16ps): bf16 convolutions cannot run here"

constexpr double kU32 = 1.0 / (1 << 24);  // float32 unit roundoff
constexpr double kU16 = 1.0 / (1 << 8);   // bfloat16 unit roundoff

ConvGeom geom(int N, int C_in, int H, int W, int C_out, int k, int stride, int pad) {
  ConvGeom g;
  g.N = N, g.C_in = C_in, g.H = H, g.W = W, g.C_out = C_out, g.kH = g.kW = k;
  g.stride_h = g.stride_w = stride, g.pad_h = g.pad_w = pad;
  return g;
}

// Odd reduction lengths in every pass (K = C_in k^2, C_out, N H_out W_out), tails, a 1x1 that
// reads x directly, the 4x4 stride-2 shape of conv2-5 and a 9x9 like conv6.
std::vector<ConvGeom> geometries() {
  return {geom(2, 5, 13, 11, 7, 4, 2, 1), geom(2, 19, 9, 10, 12, 1, 1, 0), geom(1, 3, 12, 13, 20, 3, 1, 1),
          geom(3, 16, 15, 15, 33, 4, 2, 2), geom(1, 4, 21, 19, 9, 9, 1, 4)};
}

std::vector<float> random_values(size_t n, std::mt19937& rng) {
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<float> v(n);
  for (auto& e : v) e = u(rng);
  return v;
}

std::vector<float> abs_of(std::vector<float> v) {
  for (auto& e : v) e = std::abs(e);
  return v;
}

// max over elements of |got - ref| / scale, where scale is the same sum over absolute values.
double worst_ratio(const std::vector<float>& got, const std::vector<float>& ref, const std::vector<float>& scale) {
  double r = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    if (!std::isfinite(got[i])) return INFINITY;
    r = std::max(r, std::abs(double(got[i]) - ref[i]) / std::max(double(scale[i]), 1e-30));
  }
  return r;
}

struct PassErrors {
  double forward = 0, input_grad = 0, weight_grad = 0, bias_grad = 0;
};

// Runs the three dispatched kernels on random data; each pass's error relative to the reference
// computed on absolute values (the sum of |products| that bounds a rounding error per element).
PassErrors run_passes(const ConvGeom& g, unsigned seed) {
  std::mt19937 rng(seed);
  const size_t nx = size_t(g.N) * g.C_in * g.H * g.W, ny = size_t(g.N) * g.C_out * g.H_out() * g.W_out();
  const size_t nw = size_t(g.C_out) * g.C_in * g.kH * g.kW;
  const auto x = random_values(nx, rng), w = random_values(nw, rng), b = random_values(g.C_out, rng);
  const auto gy = random_values(ny, rng);
  const auto ax = abs_of(x), aw = abs_of(w), ab = abs_of(b), agy = abs_of(gy);
  PassErrors e;
  std::vector<float> y(ny), ry(ny), sy(ny);
  conv2d_forward(g, x.data(), w.data(), b.data(), y.data());
  reference::conv2d_forward(g, x.data(), w.data(), b.data(), ry.data());
  reference::conv2d_forward(g, ax.data(), aw.data(), ab.data(), sy.data());
  e.forward = worst_ratio(y, ry, sy);
  std::vector<float> gx(nx), rgx(nx), sgx(nx);
  conv2d_backward_input(g, gy.data(), w.data(), gx.data());
  reference::conv2d_backward_input(g, gy.data(), w.data(), rgx.data());
  reference::conv2d_backward_input(g, agy.data(), aw.data(), sgx.data());
  e.input_grad = worst_ratio(gx, rgx, sgx);
  std::vector<float> gw(nw), rgw(nw), sgw(nw), gb(g.C_out), rgb(g.C_out), sgb(g.C_out);
  conv2d_backward_weight(g, x.data(), gy.data(), gw.data(), gb.data());
  reference::conv2d_backward_weight(g, x.data(), gy.data(), rgw.data(), rgb.data());
  reference::conv2d_backward_weight(g, ax.data(), agy.data(), sgw.data(), sgb.data());
  e.weight_grad = worst_ratio(gw, rgw, sgw);
  e.bias_grad = worst_ratio(gb, rgb, sgb);
  return e;
}

// The bound of one pass whose sums run over at most `depth` products: each product of two bf16
// roundings is off by 2u + u^2, and the float32 sums add a rounding per term.
double bf16_bound(int depth) { return 2 * kU16 + kU16 * kU16 + (depth + 16) * kU32; }

int max_depth(const ConvGeom& g) {
  return std::max({g.C_in * g.kH * g.kW, g.C_out * g.kH * g.kW, g.N * g.H_out() * g.W_out()});
}

class ConvBf16 : public ::testing::Test {
 protected:
  void TearDown() override {
    set_conv_algo(ConvAlgo::Auto);
    set_conv_precision(ConvPrecision::fp32);
  }
};

// The im2col GEMM in bf16, forced for every geometry, within bf16's bound; the same kernels in fp32
// far inside it (the bound is not vacuous) and bf16 measurably less accurate (it really rounded).
TEST_F(ConvBf16, GemmPassesWithinBf16BoundOfReference) {
  SKIP_WITHOUT_BF16();
  set_conv_algo(ConvAlgo::Gemm);
  unsigned seed = 1;
  for (const ConvGeom& g : geometries()) {
    SCOPED_TRACE(::testing::Message() << "N" << g.N << " Cin" << g.C_in << " " << g.H << "x" << g.W << " Cout"
                                      << g.C_out << " k" << g.kH << " s" << g.stride_h << " p" << g.pad_h);
    const double bound = bf16_bound(max_depth(g));
    set_conv_precision(ConvPrecision::fp32);
    const PassErrors f = run_passes(g, seed);
    set_conv_precision(ConvPrecision::bf16);
    const PassErrors h = run_passes(g, seed++);
    for (const auto& [name, fp32, bf16] : {std::tuple{"forward", f.forward, h.forward},
                                           std::tuple{"input grad", f.input_grad, h.input_grad},
                                           std::tuple{"weight grad", f.weight_grad, h.weight_grad}}) {
      EXPECT_LE(bf16, bound) << name << " (bf16)";
      EXPECT_GT(bf16, 0.05 * kU16) << name << ": bf16 as accurate as fp32, the operands were not rounded";
      EXPECT_LT(fp32, bound / 50) << name << " (fp32 is much tighter than the bf16 bound)";
    }
    EXPECT_LE(h.bias_grad, 1e-5) << "the bias gradient is summed in float64 in both precisions";
  }
}

// Auto under bf16 (FFT and direct layers as choose_conv_algo decides) stays within the bound.
TEST_F(ConvBf16, AutoPassesWithinBf16BoundOfReference) {
  SKIP_WITHOUT_BF16();
  set_conv_precision(ConvPrecision::bf16);
  unsigned seed = 100;
  std::vector<ConvGeom> gs = geometries();
  gs.push_back(geom(2, 6, 17, 16, 1, 2, 1, 0));  // a head: 2x2, one output channel (direct)
  for (const ConvGeom& g : gs) {
    SCOPED_TRACE(::testing::Message() << "Cin" << g.C_in << " Cout" << g.C_out << " k" << g.kH << " s" << g.stride_h);
    const PassErrors h = run_passes(g, seed++);
    const double bound = bf16_bound(max_depth(g));
    EXPECT_LE(h.forward, bound);
    EXPECT_LE(h.input_grad, bound);
    EXPECT_LE(h.weight_grad, bound);
  }
}

// ||got - ref|| / ||ref|| over all elements (the error's energy against the result's).
double relative_l2(const std::vector<float>& got, const std::vector<float>& ref) {
  double e = 0, r = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    if (!std::isfinite(got[i])) return INFINITY;
    e += (double(got[i]) - ref[i]) * (double(got[i]) - ref[i]);
    r += double(ref[i]) * ref[i];
  }
  return std::sqrt(e / std::max(r, 1e-300));
}

struct PassL2 {
  double forward = 0, input_grad = 0, weight_grad = 0;
};

// Relative L2 errors of the three passes of the FFT path (with opt) or the GEMM path against the
// reference, in the current precision, on non-negative inputs (like the ReLU'd activations the
// 9x9 layers see) and signed weights and gradients.
PassL2 l2_errors(const ConvGeom& g, unsigned seed, bool use_fft, const fft::Options& opt = {}) {
  std::mt19937 rng(seed);
  const size_t nx = size_t(g.N) * g.C_in * g.H * g.W, ny = size_t(g.N) * g.C_out * g.H_out() * g.W_out();
  const size_t nw = size_t(g.C_out) * g.C_in * g.kH * g.kW;
  const auto x = abs_of(random_values(nx, rng)), w = random_values(nw, rng), gy = random_values(ny, rng);
  PassL2 e;
  std::vector<float> y(ny), ry(ny);
  if (use_fft) fft::conv2d_forward(g, x.data(), w.data(), nullptr, y.data(), opt);
  else gemm::conv2d_forward(g, x.data(), w.data(), nullptr, y.data());
  reference::conv2d_forward(g, x.data(), w.data(), nullptr, ry.data());
  e.forward = relative_l2(y, ry);
  std::vector<float> gx(nx), rgx(nx);
  if (use_fft) fft::conv2d_backward_input(g, gy.data(), w.data(), gx.data(), opt);
  else gemm::conv2d_backward_input(g, gy.data(), w.data(), gx.data());
  reference::conv2d_backward_input(g, gy.data(), w.data(), rgx.data());
  e.input_grad = relative_l2(gx, rgx);
  std::vector<float> gw(nw), rgw(nw), gb(g.C_out), rgb(g.C_out);
  if (use_fft) fft::conv2d_backward_weight(g, x.data(), gy.data(), gw.data(), gb.data(), opt);
  else gemm::conv2d_backward_weight(g, x.data(), gy.data(), gw.data(), gb.data());
  reference::conv2d_backward_weight(g, x.data(), gy.data(), rgw.data(), rgb.data());
  e.weight_grad = relative_l2(gw, rgw);
  return e;
}

// The FFT path in bf16 rounds the spectra instead of the operands; by Parseval the error's energy
// is the same. Measured on the same data: within 2x of the bf16 GEMM's relative L2 error (both
// ~2e-3 here), not below a fifth of it (it really rounded: fp32 FFT is ~1e-7), fp32 FFT unchanged.
// Channel counts 1-7 cover the ragged 4 x 3 and 3 x 3 register tiles of the pair products; forced
// small tiles and one lane vector per chunk cover overlapping tiles and the accumulation over chunks.
TEST_F(ConvBf16, FftPassesAsAccurateAsTheBf16Gemm) {
  SKIP_WITHOUT_BF16();
  struct Case {
    ConvGeom g;
    fft::Options opt;
  };
  const std::vector<Case> cases = {
      {geom(2, 7, 40, 37, 5, 9, 1, 4), {}},           // a 9x9 layer, the tile the cost model picks
      {geom(3, 6, 33, 35, 7, 9, 1, 4), {16, 32, 1}},  // many tiles, one vector per chunk
      {geom(2, 5, 23, 29, 6, 5, 1, 2), {8, 16, 2}},   // a 5x5 like inception's
      {geom(4, 1, 30, 26, 3, 3, 1, 1), {}},           // one input channel
      {geom(2, 3, 19, 21, 1, 9, 1, 4), {16, 16, 1}},  // one output channel
      {geom(1, 4, 64, 64, 2, 9, 1, 4), {32, 32, 0}},  // conv1's channels and tile
  };
  unsigned seed = 300;
  for (const Case& c : cases) {
    const ConvGeom& g = c.g;
    SCOPED_TRACE(::testing::Message() << "N" << g.N << " Cin" << g.C_in << " " << g.H << "x" << g.W << " Cout"
                                      << g.C_out << " k" << g.kH << " tile " << c.opt.tile_h << "x" << c.opt.tile_w);
    set_conv_precision(ConvPrecision::fp32);
    const PassL2 f = l2_errors(g, seed, true, c.opt);
    set_conv_precision(ConvPrecision::bf16);
    const PassL2 h = l2_errors(g, seed, true, c.opt), m = l2_errors(g, seed, false);
    ++seed;
    for (const auto& [name, fp32, bf16, gemm] : {std::tuple{"forward", f.forward, h.forward, m.forward},
                                                 std::tuple{"input grad", f.input_grad, h.input_grad, m.input_grad},
                                                 std::tuple{"weight grad", f.weight_grad, h.weight_grad, m.weight_grad}}) {
      EXPECT_LE(bf16, 2.0 * gemm) << name << ": fft bf16 " << bf16 << ", gemm bf16 " << gemm;
      EXPECT_GE(bf16, 0.2 * gemm) << name << ": fft bf16 " << bf16 << " as accurate as fp32, the spectra were not rounded";
      EXPECT_LE(fp32, 1e-5) << name << " (fp32 FFT)";
    }
  }
}

// Bin 0 (a tile's sum) stays float32 under bf16: a plane that is constant over every tile has no
// other bin, so the forward is float32-exact although the rest of the spectra are rounded. Tiles
// of 32 (24 valid outputs) cover the 56 x 56 unpadded input exactly: no tile reaches past it.
TEST_F(ConvBf16, FftKeepsTheTileSumsInFloat32) {
  SKIP_WITHOUT_BF16();
  const ConvGeom g = geom(2, 3, 56, 56, 5, 9, 1, 0);
  std::mt19937 rng(11);
  const size_t nx = size_t(g.N) * g.C_in * g.H * g.W, ny = size_t(g.N) * g.C_out * g.H_out() * g.W_out();
  const auto w = random_values(size_t(g.C_out) * g.C_in * g.kH * g.kW, rng);
  std::vector<float> x(nx);
  for (size_t i = 0; i < nx; ++i) x[i] = 0.3f + 0.17f * float(i / (size_t(g.H) * g.W));  // constant per plane
  std::vector<float> y(ny), ry(ny);
  reference::conv2d_forward(g, x.data(), w.data(), nullptr, ry.data());
  set_conv_precision(ConvPrecision::bf16);
  fft::conv2d_forward(g, x.data(), w.data(), nullptr, y.data(), {32, 32, 0});
  EXPECT_LT(relative_l2(y, ry), 1e-6) << "bin 0 was rounded to bf16";
  // A plane that is not constant has other bins: rounded, within bf16's reach of the reference.
  for (size_t i = 0; i < nx; i += 7) x[i] += 0.5f;
  reference::conv2d_forward(g, x.data(), w.data(), nullptr, ry.data());
  fft::conv2d_forward(g, x.data(), w.data(), nullptr, y.data(), {32, 32, 0});
  EXPECT_GT(relative_l2(y, ry), 1e-5);
  EXPECT_LT(relative_l2(y, ry), 1e-2);
}

// fp32 after bf16 is the fp32 of before, bit for bit (the switch leaves no state behind).
TEST_F(ConvBf16, SwitchingBackRestoresFp32BitIdentically) {
  SKIP_WITHOUT_BF16();
  const ConvGeom g = geom(2, 16, 15, 15, 33, 4, 2, 2);
  std::mt19937 rng(5);
  const size_t nx = size_t(g.N) * g.C_in * g.H * g.W, ny = size_t(g.N) * g.C_out * g.H_out() * g.W_out();
  const size_t nw = size_t(g.C_out) * g.C_in * g.kH * g.kW;
  const auto x = random_values(nx, rng), w = random_values(nw, rng), gy = random_values(ny, rng);
  auto run = [&] {
    std::vector<float> out(ny + nx + nw);
    conv2d_forward(g, x.data(), w.data(), nullptr, out.data());
    conv2d_backward_input(g, gy.data(), w.data(), out.data() + ny);
    conv2d_backward_weight(g, x.data(), gy.data(), out.data() + ny + nx, nullptr);
    return out;
  };
  ASSERT_EQ(conv_precision(), ConvPrecision::fp32) << "the default";
  const auto before = run();
  std::vector<float> during;
  {
    ScopedConvPrecision bf16(ConvPrecision::bf16);
    EXPECT_EQ(conv_precision(), ConvPrecision::bf16);
    during = run();
  }
  EXPECT_EQ(conv_precision(), ConvPrecision::fp32) << "ScopedConvPrecision restores";
  const auto after_scope = run();
  set_conv_precision(ConvPrecision::bf16);
  (void)run();
  set_conv_precision(ConvPrecision::fp32);
  const auto after_set = run();
  EXPECT_EQ(0, std::memcmp(before.data(), after_scope.data(), before.size() * sizeof(float)));
  EXPECT_EQ(0, std::memcmp(before.data(), after_set.data(), before.size() * sizeof(float)));
  EXPECT_NE(0, std::memcmp(before.data(), during.data(), before.size() * sizeof(float))) << "bf16 ran";
}

// A ThreadConvPrecision changes this thread's convolutions only: a thread running meanwhile keeps the
// process-wide fp32, bit for bit; the override ends with its scope.
TEST_F(ConvBf16, ThreadPrecisionLeavesOtherThreadsAtTheProcessPrecision) {
  SKIP_WITHOUT_BF16();
  const ConvGeom g = geom(3, 16, 15, 15, 33, 4, 2, 2);
  std::mt19937 rng(6);
  const size_t nx = size_t(g.N) * g.C_in * g.H * g.W, ny = size_t(g.N) * g.C_out * g.H_out() * g.W_out();
  const size_t nw = size_t(g.C_out) * g.C_in * g.kH * g.kW;
  const auto x = random_values(nx, rng), w = random_values(nw, rng);
  auto run = [&] {
    std::vector<float> y(ny);
    conv2d_forward(g, x.data(), w.data(), nullptr, y.data());
    return y;
  };
  const auto fp32 = run();
  std::vector<float> bf16;
  {
    ScopedConvPrecision scoped(ConvPrecision::bf16);
    bf16 = run();
  }
  ASSERT_NE(0, std::memcmp(fp32.data(), bf16.data(), ny * sizeof(float))) << "bf16 ran";
  std::vector<std::vector<float>> in_bf16_thread, in_other_thread;
  std::thread a([&] {
    ThreadConvPrecision mine(ConvPrecision::bf16);
    for (int i = 0; i < 20; ++i) in_bf16_thread.push_back(run());
    EXPECT_EQ(conv_precision(), ConvPrecision::bf16);
  });
  std::thread b([&] {
    for (int i = 0; i < 20; ++i) in_other_thread.push_back(run());
  });
  a.join();
  b.join();
  for (const auto& y : in_bf16_thread) EXPECT_EQ(0, std::memcmp(bf16.data(), y.data(), ny * sizeof(float)));
  for (const auto& y : in_other_thread) EXPECT_EQ(0, std::memcmp(fp32.data(), y.data(), ny * sizeof(float)));
  EXPECT_EQ(conv_precision(), ConvPrecision::fp32);
  {
    ThreadConvPrecision outer(ConvPrecision::bf16);
    {
      ThreadConvPrecision inner(ConvPrecision::fp32);
      EXPECT_EQ(conv_precision(), ConvPrecision::fp32);
    }
    EXPECT_EQ(conv_precision(), ConvPrecision::bf16) << "the inner scope restores the outer one";
  }
  EXPECT_EQ(conv_precision(), ConvPrecision::fp32);
}

// Without AVX512_BF16 asking for bf16 is one clear line naming the instruction set; fp32 still works.
TEST_F(ConvBf16, NoBf16CpuIsOneClearError) {
  ASSERT_EQ(std::getenv("GRASP_PRETEND_NO_BF16"), nullptr) << "run this test without GRASP_PRETEND_NO_BF16";
  setenv("GRASP_PRETEND_NO_BF16", "1", 1);
  std::string message;
  try {
    set_conv_precision(ConvPrecision::bf16);
  } catch (const Error& e) {
    message = e.what();
  }
  unsetenv("GRASP_PRETEND_NO_BF16");
  EXPECT_NE(message.find("AVX512_BF16"), std::string::npos) << message;
  EXPECT_NE(message.find("bf16"), std::string::npos) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << "one line: " << message;
  EXPECT_EQ(conv_precision(), ConvPrecision::fp32) << "the failed switch changed nothing";
  EXPECT_NO_THROW(set_conv_precision(ConvPrecision::fp32));
}

TEST(ConvPrecisionNames, ParseAndName) {
  EXPECT_EQ(conv_precision_from_name("fp32", "x"), ConvPrecision::fp32);
  EXPECT_EQ(conv_precision_from_name("bf16", "x"), ConvPrecision::bf16);
  EXPECT_STREQ(conv_precision_name(ConvPrecision::bf16), "bf16");
  try {
    conv_precision_from_name("fp16", "--precision");
    FAIL() << "fp16 accepted";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "--precision: expected fp32 or bf16, got 'fp16'");
  }
}

}  // namespace
}  // namespace grasp::kernels
