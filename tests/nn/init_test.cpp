// Initialisers against torch.nn.init's documented formulas: sample moments and bounds of large tensors.
#include "nn/init.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "nn/layers.h"
#include "nn/module.h"

using namespace grasp;
using namespace grasp::nn;

namespace {

// PyTorch's _calculate_fan_in_and_fan_out, written out from its documentation: for a weight of
// shape [size0, size1, k...] the receptive field is prod(k), fan_in = size1 * receptive and
// fan_out = size0 * receptive. For Conv2d [out, in, k, k] that is in*k*k / out*k*k; for
// ConvTranspose2d [in, out, k, k] it is out*k*k / in*k*k; for a linear [out, in] weight in / out.
double torch_fan_in(const Shape& s) { return double(s[1]) * (s.size() > 2 ? double(s[2]) * s[3] : 1.0); }
double torch_fan_out(const Shape& s) { return double(s[0]) * (s.size() > 2 ? double(s[2]) * s[3] : 1.0); }

// torch.nn.init.calculate_gain('relu') = sqrt(2).
const double kReluGain = std::sqrt(2.0);

// How many standard errors an estimate may be from its expectation: a correct initialiser fails
// with probability below 1e-6 per check, while a wrong fan or gain (a factor >= 1.3 in the
// variance of these tensors) is many tolerances away.
constexpr double kSigmas = 5.0;

struct Moments {
  double n = 0, mean = 0, var = 0, max_abs = 0;
};

Moments moments_of(const Tensor& t) {
  Moments m;
  const std::vector<float> v = t.to_vector();
  m.n = double(v.size());
  for (float x : v) m.mean += x;
  m.mean /= m.n;
  for (float x : v) {
    m.var += (x - m.mean) * (x - m.mean);
    m.max_abs = std::max(m.max_abs, std::fabs(double(x)));
  }
  m.var /= m.n - 1;
  return m;
}

// N(0, std^2): the sample mean has standard error std/sqrt(n), the sample variance std^2*sqrt(2/(n-1)).
void expect_normal(const Tensor& t, double std, const std::string& what) {
  const Moments m = moments_of(t);
  EXPECT_NEAR(m.mean, 0.0, kSigmas * std / std::sqrt(m.n)) << what;
  EXPECT_NEAR(m.var, std * std, kSigmas * std * std * std::sqrt(2.0 / (m.n - 1))) << what;
}

// U(-b, b): every value within b, the largest |value| within b*(1 - 15/n) of it (probability of
// falling short (1 - 15/n)^n < e^-15), mean 0 with standard error b/sqrt(3n), variance b^2/3 with
// standard error b^2*sqrt(4/45/n) (Var(x^2) = E x^4 - (E x^2)^2 = b^4/5 - b^4/9).
void expect_uniform(const Tensor& t, double b, const std::string& what) {
  const Moments m = moments_of(t);
  EXPECT_LE(m.max_abs, b * (1 + 1e-6)) << what;  // float rounding of the bound
  EXPECT_GE(m.max_abs, b * (1 - 15.0 / m.n)) << what;
  EXPECT_NEAR(m.mean, 0.0, kSigmas * b / std::sqrt(3 * m.n)) << what;
  EXPECT_NEAR(m.var, b * b / 3, kSigmas * b * b * std::sqrt(4.0 / 45.0 / m.n)) << what;
}

// Shapes with every fan distinct, so a fan taken from the wrong dimension changes the expectation.
const Shape kConvWeight{128, 48, 3, 3};        // Conv2d(48 -> 128, k 3): fan_in 432, fan_out 1152
const Shape kConvTransposeWeight{24, 96, 5, 5};  // ConvTranspose2d(24 -> 96, k 5): fan_in 2400, fan_out 600
const Shape kLinearWeight{300, 200};           // Linear(200 -> 300): fan_in 200, fan_out 300

}  // namespace

TEST(Init, FansFollowPytorchForConvTransposedConvAndLinear) {
  for (const Shape& s : {kConvWeight, kConvTransposeWeight, kLinearWeight}) {
    const Tensor w = Tensor::zeros(s);
    const auto layout = s == kConvTransposeWeight ? init::FanLayout::ConvTranspose : init::FanLayout::Conv;
    EXPECT_EQ(init::fan_in(w, layout), torch_fan_in(s));
    EXPECT_EQ(init::fan_out(w, layout), torch_fan_out(s));
  }
}

// torch.nn.init.kaiming_normal_(w, mode='fan_in', nonlinearity='relu'): N(0, gain^2 / fan_in).
TEST(Init, KaimingNormalReluHasStdGainOverSqrtFanIn) {
  manual_seed(11);
  for (const Shape& s : {kConvWeight, kConvTransposeWeight, kLinearWeight}) {
    Tensor w = Tensor::zeros(s);
    const auto layout = s == kConvTransposeWeight ? init::FanLayout::ConvTranspose : init::FanLayout::Conv;
    init::kaiming_normal_relu(w, layout);
    expect_normal(w, kReluGain / std::sqrt(torch_fan_in(s)), "kaiming " + std::to_string(torch_fan_in(s)));
  }
}

// torch.nn.init.xavier_uniform_(w, gain): U(-b, b), b = gain * sqrt(6 / (fan_in + fan_out)).
TEST(Init, XavierUniformBoundIsGainTimesSqrtSixOverFanSum) {
  manual_seed(12);
  for (const double gain : {1.0, kReluGain}) {
    for (const Shape& s : {kConvWeight, kConvTransposeWeight, kLinearWeight}) {
      Tensor w = Tensor::zeros(s);
      const auto layout = s == kConvTransposeWeight ? init::FanLayout::ConvTranspose : init::FanLayout::Conv;
      init::xavier_uniform(w, layout, float(gain));
      expect_uniform(w, gain * std::sqrt(6.0 / (torch_fan_in(s) + torch_fan_out(s))),
                     "xavier gain " + std::to_string(gain) + " fan_in " + std::to_string(torch_fan_in(s)));
    }
  }
}

// PyTorch's default Conv2d / ConvTranspose2d init: weight kaiming_uniform_(a = sqrt(5)), i.e.
// bound = gain * sqrt(3 / fan_in) with gain = sqrt(2 / (1 + a^2)) = sqrt(1/3), so 1 / sqrt(fan_in);
// bias U(-1/sqrt(fan_in), 1/sqrt(fan_in)) with the weight's fan_in.
TEST(Init, PytorchDefaultOfConvLayersIsUniformOneOverSqrtFanIn) {
  manual_seed(13);
  const double a = std::sqrt(5.0), gain = std::sqrt(2.0 / (1 + a * a));
  const Conv2d conv(Conv2dConfig{.in = 48, .out = 128, .kernel = 3});
  const ConvTranspose2d convt(ConvTranspose2dConfig{.in = 24, .out = 96, .kernel = 5});
  ASSERT_EQ(conv.weight.shape(), kConvWeight);
  ASSERT_EQ(convt.weight.shape(), kConvTransposeWeight);
  for (const auto& [weight, bias, name] : {std::tuple{conv.weight, conv.bias, "conv"}, {convt.weight, convt.bias, "convt"}}) {
    const double fan_in = torch_fan_in(weight.shape());
    const double bound = gain * std::sqrt(3.0 / fan_in);
    EXPECT_NEAR(bound, 1.0 / std::sqrt(fan_in), 1e-15);
    expect_uniform(weight, bound, std::string(name) + " weight");
    // Only 128 / 96 bias values: the bound holds exactly, the spread only loosely (all within the
    // bound and the largest above half of it: probability of failing 2^-96 for a correct init).
    const Moments m = moments_of(bias);
    EXPECT_LE(m.max_abs, bound * (1 + 1e-6)) << name << " bias";
    EXPECT_GE(m.max_abs, bound / 2) << name << " bias";
  }
}

TEST(Init, NormalAndConstantFillWithTheGivenValues) {
  manual_seed(14);
  Tensor w = Tensor::zeros({256, 256});
  init::normal(w, 0.f, 0.25f);
  expect_normal(w, 0.25, "normal(0, 0.25)");
  init::constant(w, 0.75f);
  const Moments m = moments_of(w);
  EXPECT_EQ(m.mean, 0.75);
  EXPECT_EQ(m.var, 0.0);
}
