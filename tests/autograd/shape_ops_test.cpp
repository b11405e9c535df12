// Tests of permute's copy paths (plain copy, tiled transposes, general loop) against index arithmetic.
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>

#include "autograd/autograd.h"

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
