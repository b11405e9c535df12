// Weight initialisers with PyTorch's fan conventions (ConvTranspose2d fan_in = out * kH * kW).
#pragma once
#include "autograd/tensor.h"

namespace grasp::nn::init {

enum class FanLayout { Conv, ConvTranspose };  // weight [out, in, k, k] vs [in, out, k, k]

int64_t fan_in(const ag::Tensor& w, FanLayout layout);
int64_t fan_out(const ag::Tensor& w, FanLayout layout);

void kaiming_normal_relu(ag::Tensor w, FanLayout layout);       // N(0, 2 / fan_in)
void xavier_uniform(ag::Tensor w, FanLayout layout, float gain = 1.f);
void pytorch_default(ag::Tensor w, ag::Tensor bias, FanLayout layout);  // U(+-1/sqrt(fan_in)) for both
void default_bias(ag::Tensor bias, const ag::Tensor& w, FanLayout layout);
void normal(ag::Tensor t, float mean, float std);
void constant(ag::Tensor t, float value);

}  // namespace grasp::nn::init
