// Tests of the engine itself: accumulation, long chains, grad mode, graph lifetime, error messages.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "autograd/autograd.h"
#include "common/check.h"

using namespace grasp;
using namespace grasp::ag;

static Tensor leaf(const Shape& s, float v) {
  Tensor t = Tensor::full(s, v);
  t.set_requires_grad(true);
  return t;
}

TEST(Engine, FanOutGradientsAreSummed) {
  Tensor x = leaf({3}, 2.f);
  Tensor y = add(mul(x, x), mul(x, 3.f));  // dy/dx = 2x + 3 = 7
  sum(y).backward();
  for (float g : x.grad().to_vector()) EXPECT_FLOAT_EQ(g, 7.f);
}

TEST(Engine, GradientsAccumulateAcrossBackwardCallsUntilZeroed) {
  Tensor x = leaf({2}, 1.f);
  sum(mul(x, 4.f)).backward();
  sum(mul(x, 4.f)).backward();
  EXPECT_FLOAT_EQ(x.grad().to_vector()[0], 8.f);
  x.zero_grad();
  EXPECT_FALSE(x.grad().defined());
}

TEST(Engine, LongChainHasNoStackOverflow) {
  Tensor x = leaf({1}, 1.f);
  Tensor y = x;
  for (int i = 0; i < 10000; ++i) y = add(y, 1e-4f);
  y.backward();
  EXPECT_FLOAT_EQ(x.grad().item(), 1.f);
  // and destroying an un-run chain of 100,000 nodes is iterative too
  Tensor z = x;
  for (int i = 0; i < 100000; ++i) z = mul(z, 1.f);
  z = Tensor();
  SUCCEED();
}

TEST(Engine, NoGradModeCreatesNoNodes) {
  Tensor x = leaf({2, 2}, 1.f);
  {
    NoGradGuard guard;
    EXPECT_FALSE(GradMode::is_enabled());
    Tensor y = relu(mul(x, 2.f));
    EXPECT_EQ(y.grad_fn(), nullptr);
    EXPECT_FALSE(y.requires_grad());
  }
  EXPECT_TRUE(GradMode::is_enabled());
  Tensor y = relu(mul(x, 2.f));
  ASSERT_NE(y.grad_fn(), nullptr);
  EXPECT_EQ(y.grad_fn()->name, "relu");
  // inputs that do not require grad create no node either
  Tensor c = Tensor::ones({2});
  EXPECT_EQ(mul(c, c).grad_fn(), nullptr);
}

TEST(Engine, RetainGraphAllowsASecondBackward) {
  Tensor x = leaf({1}, 3.f);
  Tensor y = mul(x, x);
  y.backward({}, /*retain_graph=*/true);
  y.backward();
  EXPECT_FLOAT_EQ(x.grad().item(), 12.f);
}

TEST(Engine, BackwardThroughAFreedGraphThrows) {
  Tensor x = leaf({1}, 3.f);
  Tensor y = mul(x, x);
  y.backward();
  try {
    y.backward();
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("second time"), std::string::npos) << e.what();
  }
}

TEST(Engine, DetachStopsGradients) {
  Tensor x = leaf({2}, 2.f);
  Tensor y = add(mul(x, x.detach()), x);  // d/dx = x + 1 = 3
  sum(y).backward();
  EXPECT_FLOAT_EQ(x.grad().to_vector()[1], 3.f);
}

TEST(Engine, ShapeErrorsNameTheOpAndShapes) {
  Tensor x = Tensor::zeros({8, 3, 16, 16}), w = Tensor::zeros({32, 4, 9, 9});
  try {
    conv2d(x, w, Tensor(), {1, 4});
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "conv2d: input [8, 3, 16, 16] has 3 channels, weight [32, 4, 9, 9] expects 4");
  }
  try {
    add(Tensor::zeros({2, 3}), Tensor::zeros({4}));
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "add: shapes [2, 3] and [4] cannot be broadcast together");
  }
  EXPECT_THROW(matmul(Tensor::zeros({2, 3}), Tensor::zeros({2, 3})), Error);
  EXPECT_THROW(Tensor::zeros({2, 3}).reshape({4, 2}), Error);
  EXPECT_THROW(slice(Tensor::zeros({2, 3}), 1, 2, 5), Error);
}

TEST(Engine, BatchNormUpdatesRunningStatisticsLikePyTorch) {
  // channel 0 values 1..4 (mean 2.5, biased var 1.25, unbiased 5/3)
  Tensor x = Tensor::from_vector({2, 1, 1, 2}, {1, 2, 3, 4});
  Tensor w = Tensor::ones({1}), b = Tensor::zeros({1}), rm = Tensor::zeros({1}), rv = Tensor::ones({1});
  Tensor y = batch_norm2d(x, w, b, rm, rv, {true, 0.1f, 1e-5f});
  EXPECT_NEAR(rm.item(), 0.25f, 1e-6);
  EXPECT_NEAR(rv.item(), 0.9f + 0.1f * 5.f / 3.f, 1e-6);
  EXPECT_NEAR(y.to_vector()[0], (1 - 2.5f) / std::sqrt(1.25f + 1e-5f), 1e-5);
  Tensor ye = batch_norm2d(x, w, b, rm, rv, {false, 0.1f, 1e-5f});
  EXPECT_NEAR(ye.to_vector()[3], (4 - rm.item()) / std::sqrt(rv.item() + 1e-5f), 1e-5);
}

TEST(Engine, DropoutIsSeededInvertedAndOffInEval) {
  Tensor x = Tensor::ones({1000});
  std::mt19937_64 g1(5), g2(5);
  Tensor a = dropout(x, 0.3f, true, g1), b = dropout(x, 0.3f, true, g2);
  EXPECT_EQ(a.to_vector(), b.to_vector());
  double s = 0;
  int zeros = 0;
  for (float v : a.to_vector()) {
    s += v;
    zeros += v == 0.f;
    if (v != 0.f) EXPECT_NEAR(v, 1.f / 0.7f, 1e-6);
  }
  EXPECT_GT(zeros, 200);
  EXPECT_LT(zeros, 400);
  std::mt19937_64 g3(5);
  EXPECT_EQ(dropout(x, 0.3f, false, g3).to_vector(), x.to_vector());
}

TEST(Engine, DropoutBackwardUsesTheForwardMaskAndKeepsOneMinusP) {
  const int64_t n = 1 << 20;
  Tensor x = Tensor::ones({n}).set_requires_grad(true);
  std::mt19937_64 gen(11);
  Tensor y = dropout(x, 0.3f, true, gen);
  Tensor z = dropout(x, 0.3f, true, gen);  // the next call draws a different mask
  y.backward(Tensor::full({n}, 2.f));
  const float* py = y.data();
  const float* pz = z.data();
  const float* pg = x.grad().data();
  int64_t kept = 0, same_as_next = 0;
  for (int64_t i = 0; i < n; ++i) {
    kept += py[i] != 0.f;
    same_as_next += (py[i] != 0.f) == (pz[i] != 0.f);
    ASSERT_FLOAT_EQ(pg[i], 2.f * py[i]) << "element " << i;  // gradient = upstream * mask * scale
  }
  EXPECT_NEAR(static_cast<double>(kept) / n, 0.7, 0.002);  // binomial std 0.00045
  // independent masks agree on 0.7^2 + 0.3^2 = 58 % of the elements
  EXPECT_NEAR(static_cast<double>(same_as_next) / n, 0.58, 0.003);
}

TEST(Engine, DropoutConv2dEqualsDropoutThenConv2d) {
  std::mt19937_64 init(3);
  Tensor x = Tensor::randn({2, 4, 9, 8}, init).set_requires_grad(true);
  Tensor w = Tensor::randn({3, 4, 2, 2}, init).set_requires_grad(true);
  Tensor b = Tensor::randn({3}, init).set_requires_grad(true);
  Tensor gy = Tensor::randn({2, 3, 8, 7}, init);
  std::mt19937_64 g1(21), g2(21);
  Tensor fused = dropout_conv2d(x, 0.25f, true, g1, w, b);
  fused.backward(gy);
  const std::vector<float> fx = x.grad().to_vector(), fw = w.grad().to_vector(), fb = b.grad().to_vector();
  x.zero_grad(), w.zero_grad(), b.zero_grad();
  Tensor plain = conv2d(dropout(x, 0.25f, true, g2), w, b);
  plain.backward(gy);
  EXPECT_EQ(fused.to_vector(), plain.to_vector());
  EXPECT_EQ(fx, x.grad().to_vector());
  EXPECT_EQ(fw, w.grad().to_vector());
  EXPECT_EQ(fb, b.grad().to_vector());
  EXPECT_EQ(g1(), g2());  // the same generator draws
  std::mt19937_64 g3(21);
  EXPECT_EQ(dropout_conv2d(x, 0.25f, false, g3, w, b).to_vector(), conv2d(x, w, b).to_vector());  // eval: no dropout
}

// Mask groups: one call equals concatenating one dropout_conv2d per group (weight and bias sliced),
// drawing from the generator in group order; on the direct path (2x2 heads) and on the others (3x3).
TEST(Engine, DropoutConv2dMaskGroupsEqualOneCallPerGroup) {
  for (const auto& [k, pad, groups] : {std::tuple{2, 0, 4}, std::tuple{2, 1, 2}, std::tuple{3, 1, 2}}) {
    SCOPED_TRACE("kernel " + std::to_string(k) + " groups " + std::to_string(groups));
    std::mt19937_64 init(11);
    Tensor x = Tensor::randn({2, 5, 9, 8}, init).set_requires_grad(true);
    Tensor w = Tensor::randn({4, 5, k, k}, init).set_requires_grad(true);
    Tensor b = Tensor::randn({4}, init).set_requires_grad(true);
    std::mt19937_64 g1(21), g2(21);
    Tensor fused = dropout_conv2d(x, 0.4f, true, g1, w, b, {1, pad}, groups);
    Tensor gy = Tensor::randn(fused.shape(), init);
    fused.backward(gy);
    const std::vector<float> fx = x.grad().to_vector(), fw = w.grad().to_vector(), fb = b.grad().to_vector();
    x.zero_grad(), w.zero_grad(), b.zero_grad();
    const int64_t per = 4 / groups;
    std::vector<Tensor> ys;
    for (int64_t i = 0; i < groups; ++i)
      ys.push_back(dropout_conv2d(x, 0.4f, true, g2, slice(w, 0, i * per, (i + 1) * per),
                                  slice(b, 0, i * per, (i + 1) * per), {1, pad}));
    Tensor separate = concat(ys, 1);
    separate.backward(gy);
    EXPECT_EQ(fused.to_vector(), separate.to_vector());
    const std::vector<float> sx = x.grad().to_vector();  // summed in another order: to rounding
    for (size_t i = 0; i < fx.size(); ++i) ASSERT_NEAR(fx[i], sx[i], 1e-5f * (1.f + std::abs(sx[i]))) << "element " << i;
    EXPECT_EQ(fw, w.grad().to_vector());
    EXPECT_EQ(fb, b.grad().to_vector());
    EXPECT_EQ(g1(), g2());  // the same generator draws
    // The groups' masks differ: a channel of group 0 and one of group 1 see different inputs.
    std::mt19937_64 g3(21);
    Tensor ones = Tensor::ones({4, 5, k, k});
    const std::vector<float> y = dropout_conv2d(x.detach(), 0.4f, true, g3, ones, Tensor(), {1, pad}, groups).to_vector();
    const size_t plane = y.size() / 8;
    EXPECT_NE(std::vector<float>(y.begin(), y.begin() + plane),
              std::vector<float>(y.begin() + per * plane, y.begin() + (per + 1) * plane));
  }
  std::mt19937_64 gen(1);
  EXPECT_THROW(dropout_conv2d(Tensor::ones({1, 2, 4, 4}), 0.5f, true, gen, Tensor::ones({4, 2, 2, 2}), Tensor(), {}, 3),
               Error);
}

// max_pool2d against plain loops: first maximum wins, NaN propagates, -inf windows, padding, strides.
TEST(Engine, MaxPool2dMatchesNaiveLoopsWithTiesNanAndInfinity) {
  struct Case { int k, s, p; };
  // 3x3 s1 p1 has its own vectorised path: also on planes wider than one and two vectors.
  for (const auto& [c, w] : {std::pair{Case{3, 1, 1}, 13}, std::pair{Case{3, 1, 1}, 16}, std::pair{Case{3, 1, 1}, 37},
                             std::pair{Case{2, 2, 0}, 13}, std::pair{Case{3, 2, 1}, 13}, std::pair{Case{5, 3, 2}, 13},
                             std::pair{Case{1, 1, 0}, 13}}) {
    const int64_t n = 2, ch = 3, h = 11;
    std::mt19937_64 gen(c.k * 100 + c.s * 10 + c.p);
    std::uniform_int_distribution<int> level(0, 5);  // few levels: many ties
    std::vector<float> v(n * ch * h * w);
    for (auto& e : v) e = static_cast<float>(level(gen));
    v[7] = std::numeric_limits<float>::quiet_NaN();
    v[8] = v[7 + w] = v[9 + w] = std::numeric_limits<float>::quiet_NaN();  // windows with NaNs in two rows: the last one
    v[40] = -std::numeric_limits<float>::infinity();
    for (int64_t i = 0; i < w; ++i) v[(n * ch - 1) * h * w + i] = -std::numeric_limits<float>::infinity();
    Tensor x = Tensor::from_vector({n, ch, h, w}, v).set_requires_grad(true);
    Tensor y = max_pool2d(x, c.k, c.s, c.p);
    const int64_t ho = (h + 2 * c.p - c.k) / c.s + 1, wo = (w + 2 * c.p - c.k) / c.s + 1;
    ASSERT_EQ(y.shape(), (Shape{n, ch, ho, wo}));
    std::vector<float> expect_grad(v.size(), 0.f);
    const std::vector<float> got = y.to_vector();
    auto upstream = [](int64_t i) { return 1.f + 0.1f * static_cast<float>(i % 7) + 1e-3f * static_cast<float>(i); };
    for (int64_t pl = 0; pl < n * ch; ++pl)
      for (int64_t oy = 0; oy < ho; ++oy)
        for (int64_t ox = 0; ox < wo; ++ox) {
          float best = 0;
          int64_t at = -1;
          for (int ky = 0; ky < c.k; ++ky)
            for (int kx = 0; kx < c.k; ++kx) {
              const int64_t iy = oy * c.s - c.p + ky, ix = ox * c.s - c.p + kx;
              if (iy < 0 || iy >= h || ix < 0 || ix >= w) continue;
              const float e = v[(pl * h + iy) * w + ix];
              if (at < 0 || e > best || std::isnan(e)) best = e, at = (pl * h + iy) * w + ix;
            }
          const float g = got[(pl * ho + oy) * wo + ox];
          if (std::isnan(best)) EXPECT_TRUE(std::isnan(g));
          else EXPECT_EQ(g, best) << "k" << c.k << " s" << c.s << " p" << c.p << " at " << pl << "," << oy << "," << ox;
          // distinct upstream values that round differently in another order: the backward sums in
          // the outputs' raster order, as this loop does
          expect_grad[at] += upstream((pl * ho + oy) * wo + ox);
        }
    std::vector<float> gy(got.size());
    for (size_t i = 0; i < gy.size(); ++i) gy[i] = upstream(static_cast<int64_t>(i));
    y.backward(Tensor::from_vector(y.shape(), gy));
    EXPECT_EQ(x.grad().to_vector(), expect_grad) << "k" << c.k << " s" << c.s << " p" << c.p;
  }
}

TEST(Engine, NearestCodesPicksTheClosestRow) {
  Tensor codebook = Tensor::from_vector({3, 2}, {0, 0, 10, 0, 0, 10});
  Tensor z = Tensor::from_vector({4, 2}, {1, 1, 9, 1, 1, 8, 5, 0});
  const auto idx = nearest_codes(z, codebook);
  EXPECT_EQ(idx, (std::vector<int64_t>{0, 1, 2, 0}));  // (5,0) ties 0 and 1 -> lowest index
}

TEST(Engine, SmoothL1MatchesDefinition) {
  Tensor p = Tensor::from_vector({4}, {0.f, 0.5f, 2.f, -3.f}), t = Tensor::zeros({4});
  EXPECT_NEAR(smooth_l1_loss(p, t).item(), (0 + 0.125f + 1.5f + 2.5f) / 4, 1e-6);
  EXPECT_NEAR(mse_loss(p, t).item(), (0 + 0.25f + 4 + 9) / 4, 1e-6);
}

TEST(Engine, WeightedLossesAreWeightedMeans) {
  Tensor p = Tensor::from_vector({4}, {0.f, 0.5f, 2.f, -3.f}), t = Tensor::zeros({4});
  Tensor w = Tensor::from_vector({4}, {5.f, 2.f, 1.f, 0.f});  // the last element does not count
  EXPECT_NEAR(smooth_l1_loss(p, t, 1.f, w).item(), (0 + 2 * 0.125f + 1.5f) / 8, 1e-6);
  EXPECT_NEAR(mse_loss(p, t, w).item(), (0 + 2 * 0.25f + 4) / 8, 1e-6);
  // uniform weights give the plain mean
  EXPECT_NEAR(smooth_l1_loss(p, t, 1.f, Tensor::full({4}, 3.f)).item(), smooth_l1_loss(p, t).item(), 1e-6);
  EXPECT_THROW(mse_loss(p, t, Tensor::zeros({4})), grasp::Error);  // weights sum to 0
  EXPECT_THROW(mse_loss(p, t, Tensor::zeros({2, 2})), grasp::Error);  // wrong shape
}

// relu(Tensor&&) reuses the storage of a temporary, and only when no one else can read it.
TEST(Engine, ReluOfATemporaryReusesItsStorageOnlyWhenNothingElseReadsIt) {
  Tensor x = Tensor::full({4}, 0.f);
  for (int i = 0; i < 4; ++i) x.data()[i] = -1.5f + i;  // -1.5 -0.5 0.5 1.5
  x.set_requires_grad(true);

  Tensor t = mul(x, 2.f);  // mul keeps its inputs, not its output
  const float* p = t.data();
  Tensor r = relu(std::move(t));
  EXPECT_EQ(r.data(), p);
  sum(r).backward();
  EXPECT_EQ(x.grad().to_vector(), (std::vector<float>{0.f, 0.f, 2.f, 2.f}));
  x.zero_grad();

  // tanh keeps its output for its backward: relu must not overwrite it
  Tensor u = tanh(x);
  const float* q = u.data();
  Tensor r2 = relu(std::move(u));
  EXPECT_NE(r2.data(), q);
  sum(r2).backward();
  const std::vector<float> ths = tanh(x.detach()).to_vector();
  for (int i = 0; i < 4; ++i) {
    const float th = ths[static_cast<size_t>(i)];
    EXPECT_FLOAT_EQ(x.grad().data()[i], th > 0.f ? 1.f - th * th : 0.f) << i;
  }

  Tensor v = mul(x, 2.f);
  const Tensor alias = v;  // a second handle
  EXPECT_NE(relu(std::move(v)).data(), alias.data());
  EXPECT_EQ(alias.to_vector(), (std::vector<float>{-3.f, -1.f, 1.f, 3.f}));

  Tensor leaf = Tensor::full({2}, -1.f);
  leaf.set_requires_grad(true);
  const float* l = leaf.data();
  EXPECT_NE(relu(std::move(leaf)).data(), l);
}

// tanh runs on Eigen's vectorised kernel (measured: at most 4.7 float ulps, 2.8e-7, from tanh in
// double over [-12, 12] in steps of 1e-5): within 6 ulps over
// 0, subnormals, the polynomial range, saturation; +-inf to +-1, NaN stays NaN; odd symmetry.
TEST(Engine, TanhIsWithinSixUlpsOfLibmAndKeepsItsSpecialValues) {
  std::vector<float> v = {0.f, -0.f, 1e-40f, -1e-40f, 1e-30f, 1e-8f, 1e-4f, 0.5f, 0.625f, 1.f, 2.f, 4.f, 7.9f, 9.f, 20.f,
                          88.f, 1e30f, std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity()};
  for (float a = -10.f; a <= 10.f; a += 0.00137f) v.push_back(a);
  const Tensor y = tanh(Tensor::from_vector({static_cast<int64_t>(v.size())}, v));
  const std::vector<float> out = y.to_vector();
  for (size_t i = 0; i < v.size(); ++i) {
    const double want = std::tanh(static_cast<double>(v[i]));
    const float ulp = std::nextafter(static_cast<float>(std::abs(want)), 2.f) - static_cast<float>(std::abs(want));
    ASSERT_LE(std::abs(out[i] - want), 6.0 * ulp + 1e-45) << "tanh(" << v[i] << ") = " << out[i] << ", want " << want;
    ASSERT_LE(std::abs(out[i]), 1.f) << v[i];
  }
  const std::vector<float> nan = tanh(Tensor::from_vector({1}, {std::nanf("")})).to_vector();
  EXPECT_TRUE(std::isnan(nan[0]));
  const std::vector<float> pm = tanh(Tensor::from_vector({2}, {0.3f, -0.3f})).to_vector();
  EXPECT_EQ(pm[0], -pm[1]);
}

// Fan-in: every consumer's gradient counts once, past the bound on pending gradients (8) too, and a
// gradient tensor delivered twice (add's backward returns its incoming gradient to both inputs) is
// not summed into itself.
TEST(Engine, FanInSumsEveryConsumersGradientOnce) {
  Tensor x = Tensor::from_vector({2}, {1.5f, -2.f}).set_requires_grad(true);
  std::vector<Tensor> terms;
  for (int i = 0; i < 11; ++i) terms.push_back(sum(mul(x, static_cast<float>(i + 1))));
  Tensor total = terms[0];
  for (size_t i = 1; i < terms.size(); ++i) total = add(total, terms[i]);
  total.backward();
  EXPECT_EQ(x.grad().to_vector(), (std::vector<float>{66.f, 66.f}));  // 1 + 2 + ... + 11

  x.zero_grad();
  Tensor t = mul(x, 3.f);
  Tensor loss = add(sum(add(t, t)), sum(mul(t, 0.5f)));  // dt = 2 + 0.5
  loss.backward();
  EXPECT_EQ(x.grad().to_vector(), (std::vector<float>{7.5f, 7.5f}));

  // Large tensors take the parallel blocked sum: the same values as summing in order.
  const int64_t n = 100003;
  std::mt19937_64 gen(4);
  Tensor big = Tensor::randn({n}, gen).set_requires_grad(true);
  std::vector<Tensor> weights;
  Tensor acc;
  for (int i = 0; i < 5; ++i) {
    weights.push_back(Tensor::randn({n}, gen));
    const Tensor term = sum(mul(big, weights.back()));
    acc = i == 0 ? term : add(acc, term);
  }
  acc.backward();
  const std::vector<float> got = big.grad().to_vector();
  for (int64_t i = 0; i < n; i += 997) {
    double want = 0;
    for (const Tensor& w : weights) want += w.data()[i];
    ASSERT_NEAR(got[static_cast<size_t>(i)], want, 1e-5) << i;
  }
}
