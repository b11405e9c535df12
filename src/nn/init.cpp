// Weight initialisers drawing from the nn generator.
#include "nn/init.h"

#include <cmath>

#include "nn/module.h"

namespace grasp::nn::init {

static int64_t receptive(const ag::Tensor& w) {
  int64_t r = 1;
  for (int64_t i = 2; i < w.dim(); ++i) r *= w.size(i);
  return r;
}

int64_t fan_in(const ag::Tensor& w, FanLayout layout) {
  (void)layout;  // PyTorch uses size(1) * receptive for both layouts
  return w.size(1) * receptive(w);
}

int64_t fan_out(const ag::Tensor& w, FanLayout layout) {
  (void)layout;
  return w.size(0) * receptive(w);
}

static void fill_normal(ag::Tensor t, float mean, float std) {
  std::normal_distribution<float> d(mean, std);
  for (int64_t i = 0; i < t.numel(); ++i) t.data()[i] = d(generator());
}

static void fill_uniform(ag::Tensor t, float bound) {
  std::uniform_real_distribution<float> d(-bound, bound);
  for (int64_t i = 0; i < t.numel(); ++i) t.data()[i] = d(generator());
}

void kaiming_normal_relu(ag::Tensor w, FanLayout layout) {
  fill_normal(w, 0.f, std::sqrt(2.f / static_cast<float>(fan_in(w, layout))));
}

void xavier_uniform(ag::Tensor w, FanLayout layout, float gain) {
  fill_uniform(w, gain * std::sqrt(6.f / static_cast<float>(fan_in(w, layout) + fan_out(w, layout))));
}

void default_bias(ag::Tensor bias, const ag::Tensor& w, FanLayout layout) {
  if (bias.defined()) fill_uniform(bias, 1.f / std::sqrt(static_cast<float>(fan_in(w, layout))));
}

void pytorch_default(ag::Tensor w, ag::Tensor bias, FanLayout layout) {
  // kaiming_uniform(a = sqrt(5)) reduces to U(+-1/sqrt(fan_in))
  fill_uniform(w, 1.f / std::sqrt(static_cast<float>(fan_in(w, layout))));
  default_bias(bias, w, layout);
}

void normal(ag::Tensor t, float mean, float std) { fill_normal(t, mean, std); }
void constant(ag::Tensor t, float value) { t.fill_(value); }

}  // namespace grasp::nn::init
