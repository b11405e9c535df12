// Finite-difference gradient checks for every op of the engine (tolerances in gradcheck.h).
#include "gradcheck.h"

#include <gtest/gtest.h>

using namespace grasp;
using namespace grasp::ag;
using grasp::testing::param;
using V = std::vector<Tensor>;

// Values kept away from the kinks of relu / smooth-L1 / max ties: |x| >= 0.1 and distinct.
static Tensor away_from_zero(const Shape& s, uint64_t seed) {
  Tensor t = param(s, seed);
  for (int64_t i = 0; i < t.numel(); ++i) {
    float& v = t.data()[i];
    v = (v >= 0 ? 0.1f + v : -0.1f + v) + 1e-3f * static_cast<float>(i % 97);
  }
  return t;
}

TEST(Gradcheck, AddSubMulDivSameShape) {
  Tensor a = param({3, 4}, 1), b = param({3, 4}, 2);
  EXPECT_GRADCHECK([](const V& x) { return add(x[0], x[1]); }, {a, b});
  EXPECT_GRADCHECK([](const V& x) { return sub(x[0], x[1]); }, {a, b});
  EXPECT_GRADCHECK([](const V& x) { return mul(x[0], x[1]); }, {a, b});
  Tensor pos = param({3, 4}, 3);
  for (int64_t i = 0; i < pos.numel(); ++i) pos.data()[i] = 1.f + std::fabs(pos.data()[i]);
  EXPECT_GRADCHECK([](const V& x) { return div(x[0], x[1]); }, {a, pos});
}

TEST(Gradcheck, BroadcastPerChannelAndScalar) {
  Tensor x = param({2, 3, 4, 5}, 4), c = param({1, 3, 1, 1}, 5), s = param({}, 6), row = param({5}, 7);
  EXPECT_GRADCHECK([](const V& v) { return add(v[0], v[1]); }, {x, c});
  EXPECT_GRADCHECK([](const V& v) { return mul(v[0], v[1]); }, {x, c});
  EXPECT_GRADCHECK([](const V& v) { return sub(v[1], v[0]); }, {x, s});
  EXPECT_GRADCHECK([](const V& v) { return mul(v[0], v[1]); }, {x, row});
  Tensor cpos = param({1, 3, 1, 1}, 8);
  for (int64_t i = 0; i < 3; ++i) cpos.data()[i] = 1.5f + std::fabs(cpos.data()[i]);
  EXPECT_GRADCHECK([](const V& v) { return div(v[0], v[1]); }, {x, cpos});
}

TEST(Gradcheck, UnaryOps) {
  Tensor x = away_from_zero({4, 5}, 9);
  Tensor p = param({4, 5}, 10);
  for (int64_t i = 0; i < p.numel(); ++i) p.data()[i] = 0.5f + std::fabs(p.data()[i]);
  EXPECT_GRADCHECK([](const V& v) { return neg(v[0]); }, {x});
  EXPECT_GRADCHECK([](const V& v) { return exp(v[0]); }, {x});
  EXPECT_GRADCHECK([](const V& v) { return log(v[0]); }, {p});
  EXPECT_GRADCHECK([](const V& v) { return pow(v[0], 2.5f); }, {p});
  EXPECT_GRADCHECK([](const V& v) { return sqrt(v[0]); }, {p});
  EXPECT_GRADCHECK([](const V& v) { return relu(v[0]); }, {x});
  EXPECT_GRADCHECK([](const V& v) { return sigmoid(v[0]); }, {x});
  EXPECT_GRADCHECK([](const V& v) { return tanh(v[0]); }, {x});
}

TEST(Gradcheck, Reductions) {
  Tensor x = param({2, 3, 4}, 11);
  EXPECT_GRADCHECK([](const V& v) { return sum(v[0]); }, {x});
  EXPECT_GRADCHECK([](const V& v) { return mean(v[0]); }, {x});
  EXPECT_GRADCHECK([](const V& v) { return sum(v[0], {1}); }, {x});
  EXPECT_GRADCHECK([](const V& v) { return mean(v[0], {0, 2}, true); }, {x});
  EXPECT_GRADCHECK([](const V& v) { return sum(v[0], {-1}, false); }, {x});
}

TEST(Gradcheck, ShapeOps) {
  Tensor x = param({2, 3, 4}, 12), y = param({2, 5, 4}, 13);
  EXPECT_GRADCHECK([](const V& v) { return v[0].reshape({6, 4}); }, {x});
  EXPECT_GRADCHECK([](const V& v) { return permute(v[0], {2, 0, 1}); }, {x});
  EXPECT_GRADCHECK([](const V& v) { return concat({v[0], v[1]}, 1); }, {x, y});
  EXPECT_GRADCHECK([](const V& v) { return slice(v[0], 2, 1, 3); }, {x});
  EXPECT_GRADCHECK([](const V& v) { return concat({v[0], v[0]}, -1); }, {x});
}

TEST(Gradcheck, Matmul) {
  Tensor a = param({3, 5}, 14), b = param({5, 2}, 15);
  EXPECT_GRADCHECK([](const V& v) { return matmul(v[0], v[1]); }, {a, b});
}

TEST(Gradcheck, Conv2d) {
  Tensor x = param({2, 3, 7, 6}, 16), w = param({4, 3, 3, 3}, 17, 0.3f), b = param({4}, 18);
  EXPECT_GRADCHECK([](const V& v) { return conv2d(v[0], v[1], v[2], {1, 1}); }, {x, w, b});
  EXPECT_GRADCHECK([](const V& v) { return conv2d(v[0], v[1], v[2], {2, 0}); }, {x, w, b});
  Tensor w4 = param({2, 3, 4, 4}, 19, 0.3f);
  EXPECT_GRADCHECK([](const V& v) { return conv2d(v[0], v[1], Tensor(), {2, 1}); }, {x, w4});
}

TEST(Gradcheck, ConvTranspose2d) {
  Tensor x = param({2, 3, 5, 4}, 20), w = param({3, 2, 4, 4}, 21, 0.3f), b = param({2}, 22);
  EXPECT_GRADCHECK([](const V& v) { return conv_transpose2d(v[0], v[1], v[2], {2, 1, 1}); }, {x, w, b});
  EXPECT_GRADCHECK([](const V& v) { return conv_transpose2d(v[0], v[1], v[2], {2, 2, 1}); }, {x, w, b});
  Tensor w3 = param({3, 2, 3, 3}, 23, 0.3f);
  EXPECT_GRADCHECK([](const V& v) { return conv_transpose2d(v[0], v[1], v[2], {1, 1, 0}); }, {x, w3, b});
}

TEST(Gradcheck, MaxPool2d) {
  Tensor x = param({2, 2, 6, 5}, 24);
  // distinct values so that no window has a tie
  for (int64_t i = 0; i < x.numel(); ++i) x.data()[i] = 0.05f * static_cast<float>((i * 37) % x.numel()) + 0.01f * x.data()[i];
  EXPECT_GRADCHECK([](const V& v) { return max_pool2d(v[0], 3, 1, 1); }, {x});
  EXPECT_GRADCHECK([](const V& v) { return max_pool2d(v[0], 2, 2, 0); }, {x});
}

TEST(Gradcheck, BatchNorm2dTrainingAndEval) {
  Tensor x = param({3, 2, 4, 3}, 25), w = param({2}, 26), b = param({2}, 27);
  Tensor rm = Tensor::zeros({2}), rv = Tensor::ones({2});
  EXPECT_GRADCHECK([&](const V& v) { return batch_norm2d(v[0], v[1], v[2], rm, rv, {true, 0.1f, 1e-5f}); }, {x, w, b});
  Tensor rm2 = Tensor::full({2}, 0.3f), rv2 = Tensor::full({2}, 1.7f);
  EXPECT_GRADCHECK([&](const V& v) { return batch_norm2d(v[0], v[1], v[2], rm2, rv2, {false, 0.1f, 1e-5f}); }, {x, w, b});
}

TEST(Gradcheck, BatchNorm2dWithItsReLU) {
  Tensor x = param({3, 2, 4, 3}, 25), w = param({2}, 26), b = param({2}, 27);
  Tensor rm = Tensor::zeros({2}), rv = Tensor::ones({2});
  EXPECT_GRADCHECK([&](const V& v) { return batch_norm2d(v[0], v[1], v[2], rm, rv, {true, 0.1f, 1e-5f, true}); }, {x, w, b});
  Tensor rm2 = Tensor::full({2}, 0.3f), rv2 = Tensor::full({2}, 1.7f);
  EXPECT_GRADCHECK([&](const V& v) { return batch_norm2d(v[0], v[1], v[2], rm2, rv2, {false, 0.1f, 1e-5f, true}); }, {x, w, b});
}

// The fused op is relu(batch_norm2d(...)) bit for bit, forward and every gradient, over a long
// channel (several 256-value chunks of the sums) with about half the outputs cut by the ReLU.
TEST(BatchNormReLU, FusedEqualsBatchNormThenReLUBitForBit) {
  for (bool training : {true, false}) {
    std::vector<std::vector<float>> grads[2];
    std::vector<float> outs[2];
    for (int fused = 0; fused < 2; ++fused) {
      Tensor x = param({2, 3, 20, 30}, 40), w = param({3}, 41), b = param({3}, 42);
      Tensor rm = Tensor::full({3}, 0.1f), rv = Tensor::full({3}, 0.9f);
      Tensor g = param({2, 3, 20, 30}, 43);
      g.set_requires_grad(false);
      Tensor y = fused ? batch_norm2d(x, w, b, rm, rv, {training, 0.1f, 1e-5f, true})
                       : relu(batch_norm2d(x, w, b, rm, rv, {training, 0.1f, 1e-5f}));
      sum(mul(y, g)).backward();
      outs[fused] = y.to_vector();
      grads[fused] = {x.grad().to_vector(), w.grad().to_vector(), b.grad().to_vector(), rm.to_vector(), rv.to_vector()};
    }
    EXPECT_EQ(outs[0], outs[1]) << training;
    for (size_t i = 0; i < grads[0].size(); ++i) EXPECT_EQ(grads[0][i], grads[1][i]) << "training " << training << " item " << i;
    int cut = 0;
    for (float v : outs[1]) cut += v == 0.f;
    EXPECT_GT(cut, 600);
    EXPECT_LT(cut, 3000);
  }
}

TEST(Gradcheck, Dropout) {
  Tensor x = param({4, 6}, 28);
  // the same seed on every evaluation gives the same mask, so the function is deterministic
  EXPECT_GRADCHECK(
      [](const V& v) {
        std::mt19937_64 gen(99);
        return dropout(v[0], 0.4f, true, gen);
      },
      {x});
}

TEST(Gradcheck, DropoutConv2d) {
  Tensor x = param({2, 3, 6, 5}, 31), w = param({2, 3, 2, 2}, 32, 0.3f), b = param({2}, 33);
  EXPECT_GRADCHECK(
      [](const V& v) {
        std::mt19937_64 gen(7);
        return dropout_conv2d(v[0], 0.3f, true, gen, v[1], v[2]);
      },
      {x, w, b});
}

TEST(Gradcheck, DropoutConv2dWithMaskGroups) {
  Tensor x = param({2, 3, 6, 5}, 34), w = param({4, 3, 2, 2}, 35, 0.3f), b = param({4}, 36);
  EXPECT_GRADCHECK(
      [](const V& v) {
        std::mt19937_64 gen(8);
        return dropout_conv2d(v[0], 0.3f, true, gen, v[1], v[2], {1, 1}, 4);
      },
      {x, w, b});
}

TEST(Gradcheck, ConcatAddRelu) {
  Tensor a = param({2, 2, 3, 3}, 37), b = param({2, 1, 3, 3}, 38), r = param({2, 3, 3, 3}, 39);
  EXPECT_GRADCHECK([](const V& v) { return concat_add_relu({v[0], v[1]}, v[2]); }, {a, b, r});
  EXPECT_GRADCHECK([](const V& v) { return concat_add_relu({v[0], v[1]}, v[2], true); }, {a, b, r});
}

TEST(Gradcheck, Losses) {
  Tensor p = param({3, 5}, 29), t = param({3, 5}, 30);
  // keep |p - t| away from beta = 1 (the Huber kink)
  for (int64_t i = 0; i < p.numel(); ++i) {
    const float d = p.data()[i] - t.data()[i];
    if (std::fabs(std::fabs(d) - 1.f) < 0.05f) p.data()[i] += 0.2f;
  }
  EXPECT_GRADCHECK([](const V& v) { return smooth_l1_loss(v[0], v[1], 1.f); }, {p, t});
  EXPECT_GRADCHECK([](const V& v) { return smooth_l1_loss(v[0], v[1], 0.5f); }, {p, t});
  EXPECT_GRADCHECK([](const V& v) { return mse_loss(v[0], v[1]); }, {p, t});
  // weighted means: a constant weight with zeros (elements that must not contribute)
  Tensor w = Tensor::from_vector({3, 5}, {0, 1, 2, 0.5f, 3, 1, 0, 0, 4, 1, 2, 2, 0, 1, 0.25f});
  EXPECT_GRADCHECK([w](const V& v) { return smooth_l1_loss(v[0], v[1], 1.f, w); }, {p, t});
  EXPECT_GRADCHECK([w](const V& v) { return mse_loss(v[0], v[1], w); }, {p, t});
}

TEST(Gradcheck, VectorQuantizerPieces) {
  Tensor z = param({6, 3}, 31), codebook = param({5, 3}, 32);
  const auto idx = nearest_codes(z.detach(), codebook.detach());
  EXPECT_GRADCHECK([&](const V& v) { return index_select_rows(v[0], idx); }, {codebook});
  // Straight-through: the forward value is q, and the gradient reaches z unchanged (by design,
  // not the derivative of the forward value, so it is checked directly rather than numerically).
  Tensor q = index_select_rows(codebook, idx);
  Tensor st = straight_through(z, q);
  for (int64_t i = 0; i < q.numel(); ++i) EXPECT_NEAR(st.data()[i], q.data()[i], 1e-6) << i;  // x + (q - x) rounds
  Tensor g = Tensor::from_vector({6, 3}, {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18});
  z.zero_grad();
  codebook.zero_grad();
  st.backward(g);
  EXPECT_EQ(z.grad().to_vector(), g.to_vector());
  EXPECT_FALSE(codebook.grad().defined());
}

TEST(Gradcheck, DetectsABrokenBackward) {
  // A deliberately wrong backward (factor 2) must be reported: the harness can fail.
  Tensor x = param({3, 3}, 33);
  auto broken = [](const V& v) {
    Tensor y = Tensor::empty(v[0].shape());
    for (int64_t i = 0; i < y.numel(); ++i) y.data()[i] = 3.f * v[0].data()[i];
    return record("broken_scale", y, {v[0]}, {}, [](Node&, const Tensor& g) -> std::vector<Tensor> { return {mul(g, 6.f)}; });
  };
  EXPECT_NE(grasp::testing::gradcheck(broken, {x}), "");
}
