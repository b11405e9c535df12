// Shared encoder/decoder of GI-NNet and GR-ConvNet (REFERENCE.md §1.1, §2).
#include "nn/models/grasp_model.h"

#include "common/check.h"

namespace grasp::nn {

EncoderDecoderNet::EncoderDecoderNet(std::string type, ModelConfig c, bool bounded)
    : GraspModel(std::move(type), std::move(c)), bounded_heads_(bounded) {
  const int in = config.input_channels, cs = config.channel_size;
  GRASP_CHECK(in > 0 && cs > 0, type_name(), ": input_channels and channel_size must be positive, got ", in, " and ", cs);
  conv1 = register_module("conv1", std::make_shared<Conv2d>(Conv2dConfig{in, cs, 9, 1, 4}));
  bn1 = register_module("bn1", std::make_shared<BatchNorm2d>(cs));
  conv2 = register_module("conv2", std::make_shared<Conv2d>(Conv2dConfig{cs, 2 * cs, 4, 2, 1}));
  bn2 = register_module("bn2", std::make_shared<BatchNorm2d>(2 * cs));
  conv3 = register_module("conv3", std::make_shared<Conv2d>(Conv2dConfig{2 * cs, 4 * cs, 4, 2, 1}));
  bn3 = register_module("bn3", std::make_shared<BatchNorm2d>(4 * cs));
  conv4 = register_module("conv4", std::make_shared<ConvTranspose2d>(ConvTranspose2dConfig{4 * cs, 2 * cs, 4, 2, 1, 1}));
  bn4 = register_module("bn4", std::make_shared<BatchNorm2d>(2 * cs));
  conv5 = register_module("conv5", std::make_shared<ConvTranspose2d>(ConvTranspose2dConfig{2 * cs, cs, 4, 2, 2, 1}));
  bn5 = register_module("bn5", std::make_shared<BatchNorm2d>(cs));
  conv6 = register_module("conv6", std::make_shared<ConvTranspose2d>(ConvTranspose2dConfig{cs, cs, 9, 1, 4, 0}));
  for (auto* bn : {&bn1, &bn2, &bn3, &bn4, &bn5}) (*bn)->relu = true;  // each feeds a ReLU: one op, one pass
  pos_output = register_module("pos_output", std::make_shared<Conv2d>(Conv2dConfig{cs, 1, 2}));
  cos_output = register_module("cos_output", std::make_shared<Conv2d>(Conv2dConfig{cs, 1, 2}));
  sin_output = register_module("sin_output", std::make_shared<Conv2d>(Conv2dConfig{cs, 1, 2}));
  width_output = register_module("width_output", std::make_shared<Conv2d>(Conv2dConfig{cs, 1, 2}));
  const float p = config.dropout ? config.dropout_prob : 0.f;
  dropout_pos = register_module("dropout_pos", std::make_shared<Dropout>(p));
  dropout_cos = register_module("dropout_cos", std::make_shared<Dropout>(p));
  dropout_sin = register_module("dropout_sin", std::make_shared<Dropout>(p));
  dropout_wid = register_module("dropout_wid", std::make_shared<Dropout>(p));
}

GraspOutput EncoderDecoderNet::forward(const Tensor& x) {
  GRASP_CHECK(x.dim() == 4 && x.size(1) == config.input_channels, type_name(), ": input should be [N, ",
              config.input_channels, ", H, W], got ", x.shape());
  // bn1..bn5 end in their ReLU (BatchNorm2d::relu)
  Tensor h = (*bn1)((*conv1)(x));  // [N, cs, H, W]
  h = (*bn2)((*conv2)(h));         // [N, 2cs, H/2, W/2]
  h = (*bn3)((*conv3)(h));         // [N, 4cs, H/4, W/4]
  h = middle(h);
  h = (*bn4)((*conv4)(h));  // [N, 2cs, H/2+1, W/2+1]
  h = (*bn5)((*conv5)(h));  // [N, cs, H+1, W+1]
  h = (*conv6)(h);                    // [N, cs, H+1, W+1]
  // Each head: its own dropout, then a 2x2 conv. In training the two run fused (the same values and
  // generator draws) so that h is stored once, not four dropped-out copies of it (4 x 52 MB at batch 8).
  auto head = [&](Dropout& drop, Conv2d& conv) {
    if (!drop.is_training() || drop.p == 0.f) return conv(drop(h));
    return ag::dropout_conv2d(h, drop.p, true, generator(), conv.weight, conv.bias,
                              {conv.config.stride, conv.config.padding});
  };
  GraspOutput out;
  out.pos = head(*dropout_pos, *pos_output);  // [N, 1, H, W]
  out.cos = head(*dropout_cos, *cos_output);
  out.sin = head(*dropout_sin, *sin_output);
  out.width = head(*dropout_wid, *width_output);
  if (bounded_heads_) {
    out.pos = ag::sigmoid(out.pos);
    out.cos = ag::tanh(out.cos);
    out.sin = ag::tanh(out.sin);
  }
  return out;
}

}  // namespace grasp::nn
