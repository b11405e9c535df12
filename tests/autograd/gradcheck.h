// Finite-difference gradient check: central differences on a random projection of the output.
#pragma once
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "autograd/autograd.h"

namespace grasp::testing {

struct GradcheckOptions {
  // float32 engine: eps 1e-3 keeps the O(eps^2) truncation error near 1e-6 while the rounding
  // error of a float output stays below ~1e-4 relative. Tolerance |num - ana| <= atol + rtol*|num|.
  double eps = 1e-3;
  double atol = 2e-3;
  double rtol = 1e-2;
  int max_checks_per_input = 64;  // random subset of elements for large inputs
  uint64_t seed = 7;
};

// Checks d(sum(f(inputs) * R))/d(inputs[i]) for every input that requires grad.
// Returns an empty string when all agree, else a message naming the worst mismatch.
inline std::string gradcheck(const std::function<ag::Tensor(const std::vector<ag::Tensor>&)>& f,
                             std::vector<ag::Tensor> inputs, const GradcheckOptions& o = {}) {
  std::mt19937_64 gen(o.seed);
  ag::Tensor out = f(inputs);
  ag::Tensor R = ag::Tensor::randn(out.shape(), gen);
  for (auto& t : inputs)
    if (t.requires_grad()) t.zero_grad();
  out.backward(R);
  auto objective = [&]() {
    ag::NoGradGuard ng;
    ag::Tensor y = f(inputs);
    double s = 0;
    for (int64_t i = 0; i < y.numel(); ++i) s += static_cast<double>(y.data()[i]) * R.data()[i];
    return s;
  };
  std::string report;
  for (size_t k = 0; k < inputs.size(); ++k) {
    ag::Tensor& x = inputs[k];
    if (!x.defined() || !x.requires_grad()) continue;
    ag::Tensor ana = x.grad();
    if (!ana.defined()) return "input " + std::to_string(k) + ": no gradient was accumulated";
    std::vector<int64_t> idx(x.numel());
    for (int64_t i = 0; i < x.numel(); ++i) idx[i] = i;
    if (static_cast<int>(idx.size()) > o.max_checks_per_input) {
      std::shuffle(idx.begin(), idx.end(), gen);
      idx.resize(o.max_checks_per_input);
    }
    double worst = 0;
    for (int64_t i : idx) {
      float& v = x.data()[i];
      const float orig = v;
      v = static_cast<float>(orig + o.eps);
      const double up = objective();
      v = static_cast<float>(orig - o.eps);
      const double down = objective();
      v = orig;
      const double num = (up - down) / (2 * o.eps);
      const double a = ana.data()[i];
      const double excess = std::fabs(num - a) - (o.atol + o.rtol * std::fabs(num));
      if (excess > worst) {
        worst = excess;
        report = "Jacobian mismatch for input " + std::to_string(k) + " " + ag::shape_str(x.shape()) + " at flat index " +
                 std::to_string(i) + ": numerical " + std::to_string(num) + ", analytical " + std::to_string(a);
      }
    }
  }
  return report;
}

// A leaf with requires_grad and values ~ N(0, scale).
inline ag::Tensor param(const ag::Shape& shape, uint64_t seed, float scale = 1.f) {
  std::mt19937_64 gen(seed);
  ag::Tensor t = ag::Tensor::randn(shape, gen, 0.f, scale);
  t.set_requires_grad(true);
  return t;
}

}  // namespace grasp::testing

#define EXPECT_GRADCHECK(...) EXPECT_EQ(::grasp::testing::gradcheck(__VA_ARGS__), "")
