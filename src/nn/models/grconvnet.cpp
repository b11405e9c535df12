// GR-ConvNet residual blocks and Xavier-uniform initialisation.
#include "nn/models/grconvnet.h"

#include "common/check.h"
#include "nn/init.h"

namespace grasp::nn {

ResidualBlock::ResidualBlock(int c) : Layer("ResidualBlock") {
  conv1 = register_module("conv1", std::make_shared<Conv2d>(Conv2dConfig{c, c, 3, 1, 1}));
  bn1 = register_module("bn1", std::make_shared<BatchNorm2d>(c));
  conv2 = register_module("conv2", std::make_shared<Conv2d>(Conv2dConfig{c, c, 3, 1, 1}));
  bn2 = register_module("bn2", std::make_shared<BatchNorm2d>(c));
  bn1->relu = true;
}

Tensor ResidualBlock::forward(const Tensor& x) {
  Tensor h = (*bn1)((*conv1)(x));  // bn1 ends in its ReLU
  return ag::add((*bn2)((*conv2)(h)), x);
}

std::string ResidualBlock::describe() const { return str_cat("ResidualBlock(", conv1->config.in, ")"); }

GRConvNet::GRConvNet(ModelConfig c) : EncoderDecoderNet("GRConvNet", std::move(c), /*bounded_heads=*/false) {
  for (int i = 1; i <= 5; ++i)
    res.push_back(register_module("res" + std::to_string(i), std::make_shared<ResidualBlock>(4 * config.channel_size)));
  apply([](Module& m) {
    if (auto* conv = dynamic_cast<Conv2d*>(&m)) init::xavier_uniform(conv->weight, init::FanLayout::Conv);
    if (auto* convt = dynamic_cast<ConvTranspose2d*>(&m)) init::xavier_uniform(convt->weight, init::FanLayout::ConvTranspose);
  });
}

Tensor GRConvNet::middle(const Tensor& x) {
  Tensor h = x;
  for (auto& r : res) h = (*r)(h);
  return h;
}

}  // namespace grasp::nn
