// GI-NNet layers and Kaiming initialisation.
#include "nn/models/ginnet.h"

#include <cmath>

#include "common/check.h"
#include "nn/init.h"

namespace grasp::nn {

InceptionBlock::InceptionBlock(int c) : Layer("InceptionBlock") {
  const double s = c / 128.0;
  auto scaled = [s](int v) { return std::max(1, static_cast<int>(std::lround(v * s))); };
  const int n1 = scaled(36), n5 = scaled(16), np = scaled(8), r3 = scaled(32), r5 = scaled(8);
  const int n3 = c - n1 - n5 - np;  // 68 at 128 channels; absorbs the rounding elsewhere
  GRASP_CHECK(n3 >= 1, "InceptionBlock: ", c, " channels are too few for four branches");
  conv_cat1 = register_module("conv_cat1", std::make_shared<Conv2d>(Conv2dConfig{c, n1, 1}));
  conv_cat2pre = register_module("conv_cat2pre", std::make_shared<Conv2d>(Conv2dConfig{c, r3, 1}));
  conv_cat2 = register_module("conv_cat2", std::make_shared<Conv2d>(Conv2dConfig{r3, n3, 3, 1, 1}));
  conv_cat3pre = register_module("conv_cat3pre", std::make_shared<Conv2d>(Conv2dConfig{c, r5, 1}));
  conv_cat3 = register_module("conv_cat3", std::make_shared<Conv2d>(Conv2dConfig{r5, n5, 5, 1, 2}));
  conv_cat4 = register_module("conv_cat4", std::make_shared<Conv2d>(Conv2dConfig{c, np, 1}));
  pool = register_module("pool", std::make_shared<MaxPool2d>(3, 1, 1));
}

Tensor InceptionBlock::forward(const Tensor& x) {
  // Each branch ends in a ReLU; concat_add_relu applies those with the block's own (one pass).
  Tensor b1 = (*conv_cat1)(x);
  Tensor b2 = (*conv_cat2)(ag::relu((*conv_cat2pre)(x)));
  Tensor b3 = (*conv_cat3)(ag::relu((*conv_cat3pre)(x)));
  Tensor b4 = (*conv_cat4)((*pool)(x));
  return ag::concat_add_relu({b1, b2, b3, b4}, x, /*relu_parts=*/true);  // relu(concat(relu(b)) + x) [N, C, H, W]
}

std::string InceptionBlock::describe() const {
  return str_cat("InceptionBlock(", conv_cat1->config.in, ": ", conv_cat1->config.out, "/", conv_cat2->config.out, "/",
                 conv_cat3->config.out, "/", conv_cat4->config.out, ")");
}

GINNet::GINNet(ModelConfig c) : EncoderDecoderNet("GINNet", std::move(c), /*bounded_heads=*/true) {
  const int ch = 4 * config.channel_size;
  drop1 = register_module("drop1", std::make_shared<Dropout>(0.3f));
  drop2 = register_module("drop2", std::make_shared<Dropout>(0.3f));
  drop3 = register_module("drop3", std::make_shared<Dropout>(0.5f));
  for (int i = 1; i <= 5; ++i) {
    inception.push_back(register_module("inception" + std::to_string(i), std::make_shared<InceptionBlock>(ch)));
    bni.push_back(register_module("bni" + std::to_string(i), std::make_shared<BatchNorm2d>(ch)));
  }
  apply([](Module& m) {
    if (auto* conv = dynamic_cast<Conv2d*>(&m)) init::kaiming_normal_relu(conv->weight, init::FanLayout::Conv);
    if (auto* convt = dynamic_cast<ConvTranspose2d*>(&m))
      init::kaiming_normal_relu(convt->weight, init::FanLayout::ConvTranspose);
  });
}

Tensor GINNet::middle(const Tensor& x) {
  Tensor h = (*drop1)(x);
  for (int i = 0; i < 5; ++i) {
    h = (*bni[i])((*inception[i])(h));  // BN without activation after each block
    if (i == 2) h = (*drop2)(h);
  }
  return (*drop3)(h);
}

}  // namespace grasp::nn
