// The same inputs give the same bits on 1, 2 or 3 threads: the reductions whose order an OpenMP
// partition would set (conv weight gradients, the loss, a broadcast gradient's sum) add in a fixed order.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cstring>
#include <random>
#include <vector>

#include "autograd/autograd.h"
#include "autograd/kernels/conv.h"
#include "autograd/kernels/fixed_order_sum.h"

namespace grasp {
namespace {

// omp_set_num_threads for one scope; the previous count restored after.
class ScopedThreads {
 public:
  explicit ScopedThreads(int n) : old_(omp_get_max_threads()) { omp_set_num_threads(n); }
  ~ScopedThreads() { omp_set_num_threads(old_); }

 private:
  int old_;
};

std::vector<float> random_floats(size_t n, unsigned seed) {
  std::mt19937 gen(seed);
  std::normal_distribution<float> d;
  std::vector<float> v(n);
  for (auto& x : v) x = d(gen);
  return v;
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

// The im2col GEMM weight gradient (the path most convolutions of GI-NNet take in training).
TEST(ThreadInvariance, GemmConvWeightGradientHasTheSameBitsOnAnyThreadCount) {
  kernels::ConvGeom g;
  g.N = 3, g.C_in = 16, g.H = 40, g.W = 40, g.C_out = 24, g.kH = 3, g.kW = 3, g.pad_h = 1, g.pad_w = 1;
  const auto x = random_floats(size_t(g.N) * g.C_in * g.H * g.W, 1);
  const auto gy = random_floats(size_t(g.N) * g.C_out * g.H_out() * g.W_out(), 2);
  std::vector<std::vector<float>> gw, gb;
  for (int threads : {1, 2, 3}) {
    const ScopedThreads scope(threads);
    std::vector<float> w(size_t(g.C_out) * g.C_in * 9), b(g.C_out);
    kernels::gemm::conv2d_backward_weight(g, x.data(), gy.data(), w.data(), b.data());
    gw.push_back(w);
    gb.push_back(b);
  }
  for (size_t i = 1; i < gw.size(); ++i) {
    EXPECT_TRUE(same_bits(gw[0], gw[i])) << "weight gradient on " << i + 1 << " threads differs from 1 thread";
    EXPECT_TRUE(same_bits(gb[0], gb[i])) << "bias gradient on " << i + 1 << " threads differs from 1 thread";
  }
}

// The sum under the loss and the broadcast gradients: 1e16 first, then 300,000 ones (each lost in a
// running sum from 1e16, kept in a partial sum that starts elsewhere): any split that depends on the
// thread count changes the double result.
TEST(ThreadInvariance, FixedOrderSumHasTheSameBitsOnAnyThreadCount) {
  const int64_t n = 300000;
  auto value = [](int64_t i) { return i == 0 ? 1e16 : 1.0; };
  std::vector<double> sums;
  for (int threads : {1, 2, 3}) {
    const ScopedThreads scope(threads);
    sums.push_back(kernels::fixed_order_sum(n, value));
  }
  EXPECT_EQ(sums[0], sums[1]);
  EXPECT_EQ(sums[0], sums[2]);
  // The definition: blocks of 2^15 values added in order, the block totals in order.
  double want = 0;
  for (int64_t b = 0; b * 32768 < n; ++b) {
    double s = 0;
    for (int64_t k = b * 32768; k < std::min(n, (b + 1) * 32768); ++k) s += value(k);
    want += s;
  }
  EXPECT_EQ(sums[0], want);
}

// A smooth-L1 loss over a batch of maps, and its gradient through a broadcast add (sum_to_shape).
TEST(ThreadInvariance, LossAndBroadcastGradientHaveTheSameBitsOnAnyThreadCount) {
  const auto p = random_floats(4 * 4 * 96 * 96, 3), t = random_floats(p.size(), 4);
  std::vector<float> losses, grads;
  for (int threads : {1, 2, 3}) {
    const ScopedThreads scope(threads);
    ag::Tensor pred = ag::Tensor::from_vector({4, 4, 96, 96}, p);
    ag::Tensor shift = ag::Tensor::from_vector({1}, {0.25f});
    shift.set_requires_grad(true);
    const ag::Tensor target = ag::Tensor::from_vector({4, 4, 96, 96}, t);
    ag::Tensor loss = ag::smooth_l1_loss(ag::add(pred, shift), target, 1.0f);
    loss.backward();
    losses.push_back(loss.item());
    grads.push_back(shift.grad().data()[0]);
  }
  for (size_t i = 1; i < losses.size(); ++i) {
    EXPECT_EQ(std::memcmp(&losses[0], &losses[i], sizeof(float)), 0) << losses[0] << " vs " << losses[i];
    EXPECT_EQ(std::memcmp(&grads[0], &grads[i], sizeof(float)), 0) << grads[0] << " vs " << grads[i];
  }
}

}  // namespace
}  // namespace grasp

namespace grasp {
namespace {

// Every public kernel (the dispatcher's choice) on GI-NNet-like shapes, 1 vs 2 vs 3 threads.
TEST(ThreadInvariance, EveryConvKernelHasTheSameBitsOnAnyThreadCount) {
  struct Shape { int N, C_in, H, C_out, k, stride, pad; };
  const Shape shapes[] = {{2, 4, 64, 16, 9, 1, 4},  {2, 16, 64, 32, 4, 2, 1}, {2, 32, 32, 64, 4, 2, 1},
                          {2, 64, 16, 32, 1, 1, 0}, {2, 32, 16, 16, 3, 1, 1}, {2, 16, 16, 8, 5, 1, 2},
                          {3, 64, 56, 64, 3, 1, 1}};
  for (const Shape& sh : shapes) {
    kernels::ConvGeom g;
    g.N = sh.N, g.C_in = sh.C_in, g.H = g.W = sh.H, g.C_out = sh.C_out, g.kH = g.kW = sh.k;
    g.stride_h = g.stride_w = sh.stride, g.pad_h = g.pad_w = sh.pad;
    SCOPED_TRACE(::testing::Message() << "N " << g.N << " C_in " << g.C_in << " H " << g.H << " C_out " << g.C_out
                                      << " k " << g.kH << " stride " << g.stride_h);
    const auto x = random_floats(size_t(g.N) * g.C_in * g.H * g.W, 5);
    const auto w = random_floats(size_t(g.C_out) * g.C_in * g.kH * g.kW, 6);
    const auto gy = random_floats(size_t(g.N) * g.C_out * g.H_out() * g.W_out(), 7);
    std::vector<std::vector<float>> y, gx, gw;
    for (int threads : {1, 2, 3}) {
      const ScopedThreads scope(threads);
      std::vector<float> yy(gy.size()), gxx(x.size()), gww(w.size()), gb(g.C_out);
      kernels::conv2d_forward(g, x.data(), w.data(), nullptr, yy.data());
      kernels::conv2d_backward_input(g, gy.data(), w.data(), gxx.data());
      kernels::conv2d_backward_weight(g, x.data(), gy.data(), gww.data(), gb.data());
      y.push_back(yy), gx.push_back(gxx), gw.push_back(gww);
    }
    for (size_t i = 1; i < y.size(); ++i) {
      EXPECT_TRUE(same_bits(y[0], y[i])) << "forward, " << i + 1 << " threads";
      EXPECT_TRUE(same_bits(gx[0], gx[i])) << "input gradient, " << i + 1 << " threads";
      EXPECT_TRUE(same_bits(gw[0], gw[i])) << "weight gradient, " << i + 1 << " threads";
    }
  }
}

}  // namespace
}  // namespace grasp
