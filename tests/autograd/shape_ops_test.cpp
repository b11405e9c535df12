// Tests of permute's copy paths (plain copy, tiled transposes, general loop) against index arithmetic.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "autograd/autograd.h"
#include "common/check.h"

using namespace grasp;
using namespace grasp::ag;

namespace {
Tensor iota(const Shape& s) {
  Tensor t = Tensor::empty(s);
  std::iota(t.data(), t.data() + t.numel(), 0.f);
  return t;
}

// out[i0, i1, ...] = x[j] where x's axis order[k] index is i_k: the definition, one element at a time.
void expect_permuted(const Tensor& x, const std::vector<int64_t>& order) {
  const Tensor out = permute(x, order);
  const int64_t d = x.dim();
  ASSERT_EQ(out.dim(), d);
  for (int64_t k = 0; k < d; ++k) ASSERT_EQ(out.size(k), x.size(order[k]));
  std::vector<int64_t> idx(d, 0), xi(d);
  for (int64_t e = 0; e < out.numel(); ++e) {
    for (int64_t k = 0; k < d; ++k) xi[order[k]] = idx[k];
    int64_t off = 0;
    for (int64_t k = 0; k < d; ++k) off = off * x.size(k) + xi[k];
    ASSERT_EQ(out.data()[e], x.data()[off]) << "order " << ::testing::PrintToString(order) << " element " << e;
    for (int64_t k = d - 1; k >= 0; --k) {
      if (++idx[k] < out.size(k)) break;
      idx[k] = 0;
    }
  }
}
}  // namespace

TEST(Permute, EveryOrderOfAFourDimensionalTensor) {
  const Tensor x = iota({2, 3, 4, 5});
  std::vector<int64_t> order{0, 1, 2, 3};
  int orders = 0;
  do {
    expect_permuted(x, order);
    ++orders;
  } while (std::next_permutation(order.begin(), order.end()));
  EXPECT_EQ(orders, 24);
}

TEST(Permute, TransposesLargerThanOneTileAndRaggedAtTheEdges) {
  expect_permuted(iota({3, 45, 70}), {0, 2, 1});        // [A, B, C] -> [A, C, B], tiles cut at 32
  expect_permuted(iota({70, 33}), {1, 0});              // [B, C] -> [C, B]
  expect_permuted(iota({2, 64, 7, 9}), {0, 2, 3, 1});   // NCHW -> NHWC (the quantiser's)
  expect_permuted(iota({2, 7, 9, 64}), {0, 3, 1, 2});   // NHWC -> NCHW
  expect_permuted(iota({3, 5, 4, 6, 2}), {4, 1, 2, 0, 3});  // no two groups: the general loop
}

TEST(Permute, BackwardIsTheInversePermutation) {
  Tensor x = iota({2, 3, 4, 5});
  x.set_requires_grad(true);
  Tensor w = iota({2, 4, 5, 3});
  sum(mul(permute(x, {0, 2, 3, 1}), w)).backward();
  expect_permuted(w, {0, 3, 1, 2});
  const Tensor back = permute(w, {0, 3, 1, 2});
  for (int64_t i = 0; i < x.numel(); ++i) ASSERT_EQ(x.grad().data()[i], back.data()[i]);
}

// concat_add_relu: the values and gradients of relu(add(concat(parts, 1), residual)), bit for bit,
// NaN to 0 as relu; mismatched parts are one clear error.
TEST(ConcatAddRelu, EqualsTheThreeOpsAndTheirGradients) {
  std::mt19937_64 gen(12);
  std::vector<Tensor> parts = {Tensor::randn({2, 3, 4, 5}, gen), Tensor::randn({2, 1, 4, 5}, gen),
                               Tensor::randn({2, 2, 4, 5}, gen)};
  parts[1].data()[3] = std::nanf("");
  Tensor residual = Tensor::randn({2, 6, 4, 5}, gen);
  for (auto& p : parts) p.set_requires_grad(true);
  residual.set_requires_grad(true);
  const Tensor gy = Tensor::randn({2, 6, 4, 5}, gen);
  Tensor fused = concat_add_relu(parts, residual);
  fused.backward(gy);
  std::vector<std::vector<float>> got;
  for (auto& p : parts) got.push_back(p.grad().to_vector()), p.zero_grad();
  got.push_back(residual.grad().to_vector());
  residual.zero_grad();
  Tensor plain = relu(add(concat(parts, 1), residual));
  plain.backward(gy);
  EXPECT_EQ(fused.to_vector(), plain.to_vector());
  for (size_t i = 0; i < parts.size(); ++i) EXPECT_EQ(got[i], parts[i].grad().to_vector()) << "part " << i;
  EXPECT_EQ(got.back(), residual.grad().to_vector());
  // With the parts' own ReLUs folded in: relu(concat(relu(parts)) + residual).
  for (auto& p : parts) p.zero_grad();
  residual.zero_grad();
  Tensor fused2 = concat_add_relu(parts, residual, true);
  fused2.backward(gy);
  got.clear();
  for (auto& p : parts) got.push_back(p.grad().to_vector()), p.zero_grad();
  got.push_back(residual.grad().to_vector());
  residual.zero_grad();
  std::vector<Tensor> relued;
  for (const auto& p : parts) relued.push_back(relu(p));
  Tensor plain2 = relu(add(concat(relued, 1), residual));
  plain2.backward(gy);
  EXPECT_EQ(fused2.to_vector(), plain2.to_vector());
  EXPECT_NE(fused2.to_vector(), fused.to_vector());  // the parts' ReLUs matter on this data
  for (size_t i = 0; i < parts.size(); ++i) EXPECT_EQ(got[i], parts[i].grad().to_vector()) << "part " << i;
  EXPECT_EQ(got.back(), residual.grad().to_vector());
  EXPECT_THROW(concat_add_relu({parts[0], parts[1]}, residual), grasp::Error);  // 4 of 6 channels
  EXPECT_THROW(concat_add_relu({Tensor::zeros({2, 6, 4, 4})}, residual), grasp::Error);
}
