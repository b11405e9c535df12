// SGD steps against torch.optim.SGD's documented algorithm, recomputed by hand in double.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "nn/optim.h"
#include "support/compare.h"

using namespace grasp;
using namespace grasp::nn;
using grasp::testing::max_abs_diff;

namespace {

// torch.optim.SGD (dampening 0, nesterov off), per parameter and step t = 1, 2, ...:
//   g <- grad + weight_decay * theta
//   if momentum != 0: b <- g at the parameter's first step with a gradient, else momentum * b + g; g <- b
//   theta <- theta - lr * g
// A parameter without a gradient is skipped: neither theta nor b changes.
struct ReferenceSgd {
  double lr, momentum, weight_decay;
  std::map<std::string, std::vector<double>> buffer;

  void step(const std::string& name, std::vector<double>& theta, const std::vector<double>& grad) {
    std::vector<double> g(theta.size());
    for (size_t i = 0; i < g.size(); ++i) g[i] = grad[i] + weight_decay * theta[i];
    if (momentum != 0) {
      auto [it, first] = buffer.try_emplace(name, g);
      if (!first)
        for (size_t i = 0; i < g.size(); ++i) it->second[i] = momentum * it->second[i] + g[i];
      g = it->second;
    }
    for (size_t i = 0; i < g.size(); ++i) theta[i] -= lr * g[i];
  }
};

std::vector<double> to_double(const ag::Tensor& t) {
  const std::vector<float> v = t.to_vector();
  return {v.begin(), v.end()};
}

// Gradient values for step `step` of parameter `salt`: varied signs and sizes, exact in float.
std::vector<float> gradient(int step, int salt, size_t n) {
  std::vector<float> g(n);
  for (size_t i = 0; i < n; ++i) g[i] = float(std::ldexp(double((int(i) * 7 + step * 5 + salt * 3) % 11 - 5), -2));
  return g;
}

// Runs four steps of Sgd and of the reference on two parameters; `w` always has a gradient, `v`
// misses it at step 3 (skipped); the learning rate changes before step 4 as a scheduler would.
void expect_matches_reference(const SgdOptions& options) {
  ag::Tensor w = ag::Tensor::from_vector({2, 3}, {0.5f, -1.25f, 2.f, 0.75f, -0.5f, 1.5f});
  ag::Tensor v = ag::Tensor::from_vector({4}, {-2.f, 0.25f, 1.f, -0.75f});
  Sgd sgd({{"w", w}, {"v", v}}, options);
  ReferenceSgd ref{options.lr, options.momentum, options.weight_decay, {}};
  std::vector<double> w_ref = to_double(w), v_ref = to_double(v);
  for (int step = 1; step <= 4; ++step) {
    if (step == 4) {
      sgd.set_lr(options.lr / 4);
      ref.lr = double(options.lr / 4);
    }
    const std::vector<float> gw = gradient(step, 1, 6), gv = gradient(step, 2, 4);
    w.set_grad(ag::Tensor::from_vector({2, 3}, gw));
    ref.step("w", w_ref, {gw.begin(), gw.end()});
    if (step == 3) {
      v.zero_grad();
    } else {
      v.set_grad(ag::Tensor::from_vector({4}, gv));
      ref.step("v", v_ref, {gv.begin(), gv.end()});
    }
    sgd.step();
    // float32 arithmetic on values of order 1: a few ulps per step.
    EXPECT_LT(max_abs_diff(w.to_vector(), w_ref), 1e-5) << "w after step " << step;
    EXPECT_LT(max_abs_diff(v.to_vector(), v_ref), 1e-5) << "v after step " << step;
  }
  EXPECT_EQ(sgd.steps(), 4);
}

}  // namespace

TEST(Sgd, PlainStepsAreThetaMinusLrTimesGrad) {
  expect_matches_reference(SgdOptions{.lr = 0.1f, .momentum = 0.f, .weight_decay = 0.f});
}

TEST(Sgd, WeightDecayIsAddedToTheGradient) {
  expect_matches_reference(SgdOptions{.lr = 0.1f, .momentum = 0.f, .weight_decay = 0.2f});
}

TEST(Sgd, MomentumBufferStartsAtTheFirstGradient) {
  expect_matches_reference(SgdOptions{.lr = 0.1f, .momentum = 0.9f, .weight_decay = 0.f});
}

TEST(Sgd, MomentumWithWeightDecay) {
  expect_matches_reference(SgdOptions{.lr = 0.05f, .momentum = 0.8f, .weight_decay = 0.3f});
}

// Two steps written out by hand for one value (lr 0.1, momentum 0.9, weight decay 0.5, theta 1,
// gradients 2 then -1): g1 = 2 + 0.5 = 2.5, theta1 = 1 - 0.25 = 0.75;
// g2 = -1 + 0.375 = -0.625, b2 = 0.9 * 2.5 - 0.625 = 1.625, theta2 = 0.75 - 0.1625 = 0.5875.
TEST(Sgd, TwoStepsByHand) {
  ag::Tensor p = ag::Tensor::from_vector({1}, {1.f});
  Sgd sgd({{"p", p}}, SgdOptions{.lr = 0.1f, .momentum = 0.9f, .weight_decay = 0.5f});
  p.set_grad(ag::Tensor::from_vector({1}, {2.f}));
  sgd.step();
  EXPECT_NEAR(p.to_vector()[0], 0.75, 1e-7);
  p.set_grad(ag::Tensor::from_vector({1}, {-1.f}));
  sgd.step();
  EXPECT_NEAR(p.to_vector()[0], 0.5875, 1e-7);
}
